#include "campaign/sqlite_db.hpp"

#include <sqlite3.h>

#include <chrono>
#include <cmath>
#include <thread>
#include <stdexcept>

namespace grains::campaign {

namespace {

[[noreturn]] void throw_sqlite(sqlite3* db, const std::string& what) {
  throw std::runtime_error("sqlite: " + what + ": " + (db ? sqlite3_errmsg(db) : "out of memory"));
}

// sqrt for the views when the SQLite library was built without its math functions.
void sqrt_function(sqlite3_context* ctx, int, sqlite3_value** argv) {
  if (sqlite3_value_type(argv[0]) == SQLITE_NULL) {
    sqlite3_result_null(ctx);
    return;
  }
  const double x = sqlite3_value_double(argv[0]);
  if (x < 0) sqlite3_result_null(ctx);
  else sqlite3_result_double(ctx, std::sqrt(x));
}

}  // namespace

Statement::Statement(sqlite3* db, std::string_view sql) : db_(db) {
  if (sqlite3_prepare_v2(db_, sql.data(), static_cast<int>(sql.size()), &stmt_, nullptr) != SQLITE_OK)
    throw_sqlite(db_, "cannot prepare \"" + std::string(sql) + "\"");
}

Statement::~Statement() { sqlite3_finalize(stmt_); }

Statement::Statement(Statement&& o) noexcept : db_(o.db_), stmt_(o.stmt_) { o.stmt_ = nullptr; }

void Statement::fail(const char* what) const {
  throw_sqlite(db_, std::string(what) + " \"" + (stmt_ ? sqlite3_sql(stmt_) : "") + "\"");
}

Statement& Statement::bind(int i, std::int64_t v) {
  if (sqlite3_bind_int64(stmt_, i, v) != SQLITE_OK) fail("bind");
  return *this;
}
Statement& Statement::bind(int i, double v) {
  if (sqlite3_bind_double(stmt_, i, v) != SQLITE_OK) fail("bind");
  return *this;
}
Statement& Statement::bind(int i, std::string_view v) {
  if (sqlite3_bind_text(stmt_, i, v.data(), static_cast<int>(v.size()), SQLITE_TRANSIENT) != SQLITE_OK) fail("bind");
  return *this;
}
Statement& Statement::bind_null(int i) {
  if (sqlite3_bind_null(stmt_, i) != SQLITE_OK) fail("bind");
  return *this;
}

bool Statement::step() {
  const int rc = sqlite3_step(stmt_);
  if (rc == SQLITE_ROW) return true;
  if (rc == SQLITE_DONE) return false;
  fail("step");
}

void Statement::run() {
  while (step()) {
  }
  reset();
}

void Statement::reset() { sqlite3_reset(stmt_); }
int Statement::changes() const { return sqlite3_changes(db_); }
bool Statement::is_null(int c) const { return sqlite3_column_type(stmt_, c) == SQLITE_NULL; }
std::int64_t Statement::integer(int c) const { return sqlite3_column_int64(stmt_, c); }
double Statement::real(int c) const { return sqlite3_column_double(stmt_, c); }
std::optional<double> Statement::optional_real(int c) const {
  if (is_null(c)) return std::nullopt;
  return real(c);
}
std::string Statement::text(int c) const {
  const unsigned char* t = sqlite3_column_text(stmt_, c);
  return t ? std::string(reinterpret_cast<const char*>(t), static_cast<std::size_t>(sqlite3_column_bytes(stmt_, c)))
           : std::string();
}
int Statement::type(int c) const { return sqlite3_column_type(stmt_, c); }
int Statement::column_count() const { return sqlite3_column_count(stmt_); }
std::string Statement::column_name(int c) const { return sqlite3_column_name(stmt_, c); }

Database::Database(const std::string& path, Mode mode) : path_(path) {
  const int flags = mode == Mode::ReadOnly    ? SQLITE_OPEN_READONLY
                    : mode == Mode::ReadWrite ? SQLITE_OPEN_READWRITE
                                              : SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE;
  if (sqlite3_open_v2(path.c_str(), &db_, flags, nullptr) != SQLITE_OK) {
    const std::string msg = db_ ? sqlite3_errmsg(db_) : "out of memory";
    sqlite3_close(db_);
    db_ = nullptr;
    throw std::runtime_error("sqlite: cannot open " + path + ": " + msg);
  }
  sqlite3_extended_result_codes(db_, 1);
  sqlite3_busy_timeout(db_, 60000);
  // Only if the library lacks it: a user-defined function would shadow the built-in.
  sqlite3_stmt* probe = nullptr;
  const bool has_sqrt = sqlite3_prepare_v2(db_, "SELECT sqrt(4.0)", -1, &probe, nullptr) == SQLITE_OK;
  sqlite3_finalize(probe);
  if (!has_sqrt) {
    sqlite3_create_function(db_, "sqrt", 1, SQLITE_UTF8 | SQLITE_DETERMINISTIC, nullptr, sqrt_function, nullptr, nullptr);
  }
}

Database::~Database() { sqlite3_close_v2(db_); }

void Database::exec(std::string_view sql) {
  char* err = nullptr;
  const std::string s(sql);
  if (sqlite3_exec(db_, s.c_str(), nullptr, nullptr, &err) != SQLITE_OK) {
    const std::string msg = err ? err : sqlite3_errmsg(db_);
    sqlite3_free(err);
    throw std::runtime_error("sqlite: " + path_ + ": " + msg + " in \"" + s.substr(0, 200) + "\"");
  }
}

std::optional<std::string> Database::scalar_text(std::string_view sql) {
  Statement st = prepare(sql);
  if (!st.step() || st.is_null(0)) return std::nullopt;
  return st.text(0);
}

std::int64_t Database::scalar_integer(std::string_view sql) {
  Statement st = prepare(sql);
  return st.step() ? st.integer(0) : 0;
}

int Database::changes() const { return sqlite3_changes(db_); }

std::string Database::set_journal_mode_wal(double max_seconds) {
  // Switching to WAL needs an exclusive lock, and SQLite answers SQLITE_BUSY at once, without
  // its busy handler, when another connection is opening the same new file (deadlock
  // avoidance): so retry here, for as long as the busy timeout would have waited.
  const auto start = std::chrono::steady_clock::now();
  for (;;) {
    sqlite3_stmt* st = nullptr;
    int rc = sqlite3_prepare_v2(db_, "PRAGMA journal_mode=WAL", -1, &st, nullptr);
    std::string mode;
    if (rc == SQLITE_OK) {
      rc = sqlite3_step(st);
      if (rc == SQLITE_ROW) {
        const unsigned char* t = sqlite3_column_text(st, 0);
        mode = t ? reinterpret_cast<const char*>(t) : "";
        rc = SQLITE_OK;
      }
    }
    sqlite3_finalize(st);
    if (rc == SQLITE_OK) return mode;
    const int primary = rc & 0xff;
    const double waited = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if ((primary != SQLITE_BUSY && primary != SQLITE_LOCKED) || waited > max_seconds)
      throw_sqlite(db_, "step \"PRAGMA journal_mode=WAL\"");
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

Transaction::Transaction(Database& db, bool immediate) : db_(db), nested_(sqlite3_get_autocommit(db.handle()) == 0) {
  db_.exec(nested_ ? "SAVEPOINT grains_nested" : immediate ? "BEGIN IMMEDIATE" : "BEGIN");
}

Transaction::~Transaction() {
  if (open_) {
    try {
      db_.exec(nested_ ? "ROLLBACK TO grains_nested; RELEASE grains_nested" : "ROLLBACK");
    } catch (...) {
    }
  }
}

void Transaction::commit() {
  db_.exec(nested_ ? "RELEASE grains_nested" : "COMMIT");
  open_ = false;
}

}  // namespace grains::campaign
