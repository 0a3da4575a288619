#pragma once
// Thin RAII over the SQLite C API: a connection, prepared statements with typed binds and
// columns, and transactions that roll back unless committed. Errors throw with the database
// path, SQLite's message and the statement.
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

struct sqlite3;
struct sqlite3_stmt;

namespace grains::campaign {

class Statement {
 public:
  Statement(sqlite3* db, std::string_view sql);
  ~Statement();
  Statement(Statement&& o) noexcept;
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;

  // Binds are 1-based, like SQLite's.
  Statement& bind(int i, std::int64_t v);
  Statement& bind(int i, int v) { return bind(i, static_cast<std::int64_t>(v)); }
  Statement& bind(int i, long long v) { return bind(i, static_cast<std::int64_t>(v)); }
  Statement& bind(int i, unsigned long v) { return bind(i, static_cast<std::int64_t>(v)); }
  Statement& bind(int i, double v);
  Statement& bind(int i, std::string_view v);
  Statement& bind(int i, const char* v) { return bind(i, std::string_view(v)); }
  Statement& bind(int i, const std::string& v) { return bind(i, std::string_view(v)); }
  Statement& bind_null(int i);
  Statement& bind(int i, const std::optional<double>& v) { return v ? bind(i, *v) : bind_null(i); }

  bool step();         // true: a row is ready; false: done
  void run();          // step until done (for statements without rows)
  void reset();        // ready to step again, binds kept
  int changes() const;

  // Columns are 0-based, like SQLite's.
  bool is_null(int c) const;
  std::int64_t integer(int c) const;
  double real(int c) const;
  std::optional<double> optional_real(int c) const;
  std::string text(int c) const;
  int type(int c) const;  // SQLITE_INTEGER, SQLITE_FLOAT, SQLITE_TEXT, SQLITE_BLOB, SQLITE_NULL
  int column_count() const;
  std::string column_name(int c) const;

 private:
  [[noreturn]] void fail(const char* what) const;
  sqlite3* db_;
  sqlite3_stmt* stmt_ = nullptr;
};

class Database {
 public:
  enum class Mode { ReadOnly, ReadWrite, Create };
  Database(const std::string& path, Mode mode);
  ~Database();
  Database(const Database&) = delete;
  Database& operator=(const Database&) = delete;

  void exec(std::string_view sql);  // one or more statements without rows
  Statement prepare(std::string_view sql) { return Statement(db_, sql); }
  // The first column of the first row, or nullopt.
  std::optional<std::string> scalar_text(std::string_view sql);
  // PRAGMA journal_mode=WAL, retried while another connection holds the file; the mode SQLite
  // ended in ("wal", or the old mode where the file system cannot do WAL).
  std::string set_journal_mode_wal(double max_seconds = 60);
  std::int64_t scalar_integer(std::string_view sql);
  int changes() const;
  sqlite3* handle() { return db_; }
  const std::string& path() const { return path_; }

 private:
  sqlite3* db_ = nullptr;
  std::string path_;
};

// BEGIN IMMEDIATE (takes the write lock up front, so two writers queue instead of deadlocking)
// ... commit(); the destructor rolls back when commit was not reached. Inside another
// transaction it is a SAVEPOINT: atomic on its own, made durable by the outer commit (how
// `campaign collect` batches the per-job transactions of 10^5 jobs).
class Transaction {
 public:
  explicit Transaction(Database& db, bool immediate = true);
  ~Transaction();
  void commit();
  Transaction(const Transaction&) = delete;
  Transaction& operator=(const Transaction&) = delete;

 private:
  Database& db_;
  bool nested_ = false;
  bool open_ = true;
};

}  // namespace grains::campaign
