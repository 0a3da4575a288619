# Campaign manager (issue 4): spec expansion, scheduler, SQLite store, queries.
