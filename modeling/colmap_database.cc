#include "modeling/colmap_database.h"

#include <cstring>
#include <filesystem>

#include <sqlite3.h>
#include <Eigen/Geometry>

#include "io/error.h"

namespace aerograsp {
namespace {

constexpr uint64_t kMaxImageId = 2147483647;

// COLMAP 3.8's schema, as `colmap database_creator` writes it.
constexpr const char* kSchema = R"SQL(
CREATE TABLE IF NOT EXISTS cameras (
    camera_id INTEGER PRIMARY KEY AUTOINCREMENT NOT NULL,
    model INTEGER NOT NULL,
    width INTEGER NOT NULL,
    height INTEGER NOT NULL,
    params BLOB,
    prior_focal_length INTEGER NOT NULL);
CREATE TABLE IF NOT EXISTS images (
    image_id INTEGER PRIMARY KEY AUTOINCREMENT NOT NULL,
    name TEXT NOT NULL UNIQUE,
    camera_id INTEGER NOT NULL,
    prior_qw REAL, prior_qx REAL, prior_qy REAL, prior_qz REAL,
    prior_tx REAL, prior_ty REAL, prior_tz REAL,
    CONSTRAINT image_id_check CHECK(image_id >= 0 and image_id < 2147483647),
    FOREIGN KEY(camera_id) REFERENCES cameras(camera_id));
CREATE UNIQUE INDEX IF NOT EXISTS index_name ON images(name);
CREATE TABLE IF NOT EXISTS keypoints (
    image_id INTEGER PRIMARY KEY NOT NULL,
    rows INTEGER NOT NULL,
    cols INTEGER NOT NULL,
    data BLOB,
    FOREIGN KEY(image_id) REFERENCES images(image_id) ON DELETE CASCADE);
CREATE TABLE IF NOT EXISTS descriptors (
    image_id INTEGER PRIMARY KEY NOT NULL,
    rows INTEGER NOT NULL,
    cols INTEGER NOT NULL,
    data BLOB,
    FOREIGN KEY(image_id) REFERENCES images(image_id) ON DELETE CASCADE);
CREATE TABLE IF NOT EXISTS matches (
    pair_id INTEGER PRIMARY KEY NOT NULL,
    rows INTEGER NOT NULL,
    cols INTEGER NOT NULL,
    data BLOB);
CREATE TABLE IF NOT EXISTS two_view_geometries (
    pair_id INTEGER PRIMARY KEY NOT NULL,
    rows INTEGER NOT NULL,
    cols INTEGER NOT NULL,
    data BLOB,
    config INTEGER NOT NULL,
    F BLOB,
    E BLOB,
    H BLOB,
    qvec BLOB,
    tvec BLOB);
)SQL";

// A prepared statement that finalizes itself.
class Statement {
 public:
  Statement(sqlite3* db, const std::string& sql, const std::string& file) : db_(db), file_(file) {
    if (sqlite3_prepare_v2(db, sql.c_str(), -1, &stmt_, nullptr) != SQLITE_OK) {
      throw Error(file + ": sqlite: " + sqlite3_errmsg(db) + " in: " + sql);
    }
    sql_ = sql;
  }
  ~Statement() { sqlite3_finalize(stmt_); }
  void Int(int i, int64_t v) { Check(sqlite3_bind_int64(stmt_, i, v)); }
  void Real(int i, double v) { Check(sqlite3_bind_double(stmt_, i, v)); }
  void Null(int i) { Check(sqlite3_bind_null(stmt_, i)); }
  void Text(int i, const std::string& v) {
    Check(sqlite3_bind_text(stmt_, i, v.c_str(), static_cast<int>(v.size()), SQLITE_TRANSIENT));
  }
  void Blob(int i, const void* data, size_t bytes) {
    Check(sqlite3_bind_blob(stmt_, i, data, static_cast<int>(bytes), SQLITE_TRANSIENT));
  }
  // Steps once; true while rows come back.
  bool Step() {
    const int rc = sqlite3_step(stmt_);
    if (rc == SQLITE_ROW) return true;
    if (rc != SQLITE_DONE) Fail();
    return false;
  }
  sqlite3_stmt* get() { return stmt_; }

 private:
  void Check(int rc) {
    if (rc != SQLITE_OK) Fail();
  }
  [[noreturn]] void Fail() {
    throw Error(file_ + ": sqlite: " + sqlite3_errmsg(db_) + " in: " + sql_);
  }
  sqlite3* db_;
  sqlite3_stmt* stmt_ = nullptr;
  std::string file_, sql_;
};

void BindMatrix(Statement* s, int i, const Eigen::Matrix3d& m) {
  const Eigen::Matrix<double, 3, 3, Eigen::RowMajor> r = m;
  s->Blob(i, r.data(), 9 * sizeof(double));
}

std::vector<uint32_t> PackPairs(const std::vector<std::pair<uint32_t, uint32_t>>& matches,
                                bool swap) {
  std::vector<uint32_t> data;
  data.reserve(2 * matches.size());
  for (const auto& [a, b] : matches) {
    data.push_back(swap ? b : a);
    data.push_back(swap ? a : b);
  }
  return data;
}

sqlite3* OpenExisting(const std::string& path) {
  if (!std::filesystem::exists(path)) throw Error(path + ": no such COLMAP database");
  sqlite3* db = nullptr;
  if (sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr) != SQLITE_OK) {
    const std::string msg = db ? sqlite3_errmsg(db) : "out of memory";
    sqlite3_close_v2(db);
    throw Error(path + ": cannot open the COLMAP database: " + msg);
  }
  return db;
}

}  // namespace

ColmapDatabase::ColmapDatabase(const std::string& path) : path_(path), temp_path_(path + ".tmp") {
  std::error_code ec;
  std::filesystem::remove(temp_path_, ec);
  if (sqlite3_open(temp_path_.c_str(), &db_) != SQLITE_OK) {
    const std::string msg = db_ ? sqlite3_errmsg(db_) : "out of memory";
    sqlite3_close(db_);
    db_ = nullptr;
    throw Error(path + ": cannot create the COLMAP database: " + msg);
  }
  Exec("PRAGMA journal_mode = OFF; PRAGMA synchronous = OFF;");
  Exec(kSchema);
  Exec("BEGIN TRANSACTION;");
}

ColmapDatabase::~ColmapDatabase() {
  if (db_) {
    sqlite3_close_v2(db_);
    std::error_code ec;
    std::filesystem::remove(temp_path_, ec);
  }
}

void ColmapDatabase::Exec(const std::string& sql) {
  char* message = nullptr;
  if (sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, &message) != SQLITE_OK) {
    const std::string text = message ? message : "unknown error";
    sqlite3_free(message);
    throw Error(path_ + ": sqlite: " + text);
  }
}

uint64_t ColmapDatabase::PairId(uint32_t image1, uint32_t image2) {
  const uint64_t a = std::min(image1, image2), b = std::max(image1, image2);
  return a * kMaxImageId + b;
}

uint32_t ColmapDatabase::AddCamera(int model_id, int width, int height,
                                   const std::vector<double>& params, bool prior_focal_length) {
  Statement s(db_,
              "INSERT INTO cameras(camera_id, model, width, height, params, prior_focal_length) "
              "VALUES(NULL, ?, ?, ?, ?, ?);",
              path_);
  s.Int(1, model_id);
  s.Int(2, width);
  s.Int(3, height);
  s.Blob(4, params.data(), params.size() * sizeof(double));
  s.Int(5, prior_focal_length ? 1 : 0);
  s.Step();
  return static_cast<uint32_t>(sqlite3_last_insert_rowid(db_));
}

uint32_t ColmapDatabase::AddImage(const std::string& name, uint32_t camera_id, uint32_t image_id) {
  Statement s(db_,
              "INSERT INTO images(image_id, name, camera_id, prior_qw, prior_qx, prior_qy, "
              "prior_qz, prior_tx, prior_ty, prior_tz) VALUES(?, ?, ?, NULL, NULL, NULL, NULL, "
              "NULL, NULL, NULL);",
              path_);
  if (image_id > 0) {
    s.Int(1, image_id);
  } else {
    s.Null(1);
  }
  s.Text(2, name);
  s.Int(3, camera_id);
  s.Step();
  return static_cast<uint32_t>(sqlite3_last_insert_rowid(db_));
}

void ColmapDatabase::SetKeypoints(uint32_t image_id, const std::vector<Eigen::Vector2f>& xy) {
  Statement s(db_,
              "INSERT OR REPLACE INTO keypoints(image_id, rows, cols, data) VALUES(?, ?, 2, ?);",
              path_);
  std::vector<float> data;
  data.reserve(2 * xy.size());
  for (const auto& p : xy) {
    data.push_back(p.x());
    data.push_back(p.y());
  }
  s.Int(1, image_id);
  s.Int(2, static_cast<int64_t>(xy.size()));
  s.Blob(3, data.data(), data.size() * sizeof(float));
  s.Step();
}

void ColmapDatabase::SetMatches(uint32_t image1, uint32_t image2,
                                const std::vector<std::pair<uint32_t, uint32_t>>& matches) {
  Statement s(db_, "INSERT OR REPLACE INTO matches(pair_id, rows, cols, data) VALUES(?, ?, 2, ?);",
              path_);
  const std::vector<uint32_t> data = PackPairs(matches, image1 > image2);
  s.Int(1, static_cast<int64_t>(PairId(image1, image2)));
  s.Int(2, static_cast<int64_t>(matches.size()));
  s.Blob(3, data.data(), data.size() * sizeof(uint32_t));
  s.Step();
}

void ColmapDatabase::SetTwoViewGeometry(uint32_t image1, uint32_t image2,
                                        const std::vector<std::pair<uint32_t, uint32_t>>& inliers,
                                        int config, const Eigen::Matrix3d& F,
                                        const Eigen::Matrix3d& E, const Eigen::Matrix3d& H,
                                        const Eigen::Vector4d& qvec, const Eigen::Vector3d& tvec) {
  Statement s(db_,
              "INSERT OR REPLACE INTO two_view_geometries(pair_id, rows, cols, data, config, F, "
              "E, H, qvec, tvec) VALUES(?, ?, 2, ?, ?, ?, ?, ?, ?, ?);",
              path_);
  const bool swap = image1 > image2;
  const std::vector<uint32_t> data = PackPairs(inliers, swap);
  s.Int(1, static_cast<int64_t>(PairId(image1, image2)));
  s.Int(2, static_cast<int64_t>(inliers.size()));
  s.Blob(3, data.data(), data.size() * sizeof(uint32_t));
  s.Int(4, config);
  // Swapping the images transposes F and E, inverts H and the relative pose.
  Eigen::Vector4d q = qvec;
  Eigen::Vector3d t = tvec;
  if (swap) {
    const Eigen::Quaterniond r(qvec[0], qvec[1], qvec[2], qvec[3]);
    const Eigen::Quaterniond ri = r.conjugate();
    t = -(ri * tvec);
    q = Eigen::Vector4d(ri.w(), ri.x(), ri.y(), ri.z());
  }
  BindMatrix(&s, 5, swap ? Eigen::Matrix3d(F.transpose()) : F);
  BindMatrix(&s, 6, swap ? Eigen::Matrix3d(E.transpose()) : E);
  BindMatrix(&s, 7, swap ? Eigen::Matrix3d(H.inverse()) : H);
  s.Blob(8, q.data(), 4 * sizeof(double));
  s.Blob(9, t.data(), 3 * sizeof(double));
  s.Step();
}

void ColmapDatabase::Finish() {
  Exec("COMMIT;");
  if (sqlite3_close(db_) != SQLITE_OK) throw Error(path_ + ": cannot close the COLMAP database");
  db_ = nullptr;
  std::error_code ec;
  std::filesystem::rename(temp_path_, path_, ec);
  if (ec) {
    std::filesystem::remove(temp_path_, ec);
    throw Error(path_ + ": cannot move the finished COLMAP database into place");
  }
}

int64_t ColmapDatabase::CountRows(const std::string& path, const std::string& table) {
  sqlite3* db = OpenExisting(path);
  try {
    Statement s(db, "SELECT COUNT(*) FROM " + table + ";", path);
    s.Step();
    const int64_t n = sqlite3_column_int64(s.get(), 0);
    sqlite3_close_v2(db);
    return n;
  } catch (...) {
    sqlite3_close_v2(db);
    throw;
  }
}

std::vector<Eigen::Vector2f> ColmapDatabase::ReadKeypoints(const std::string& path,
                                                           uint32_t image_id) {
  sqlite3* db = OpenExisting(path);
  std::vector<Eigen::Vector2f> out;
  try {
    Statement s(db, "SELECT rows, cols, data FROM keypoints WHERE image_id = ?;", path);
    s.Int(1, image_id);
    if (s.Step()) {
      const int64_t rows = sqlite3_column_int64(s.get(), 0),
                    cols = sqlite3_column_int64(s.get(), 1);
      const int bytes = sqlite3_column_bytes(s.get(), 2);
      if (bytes != rows * cols * static_cast<int64_t>(sizeof(float)) ||
          (cols != 2 && cols != 4 && cols != 6)) {
        throw Error(path + ": keypoints of image " + std::to_string(image_id) + " are malformed");
      }
      const float* data = static_cast<const float*>(sqlite3_column_blob(s.get(), 2));
      for (int64_t r = 0; r < rows; ++r) out.emplace_back(data[r * cols], data[r * cols + 1]);
    }
  } catch (...) {
    sqlite3_close_v2(db);
    throw;
  }
  sqlite3_close_v2(db);
  return out;
}

std::vector<std::pair<uint32_t, uint32_t>> ColmapDatabase::ReadMatches(const std::string& path,
                                                                       uint32_t image1,
                                                                       uint32_t image2,
                                                                       bool two_view_geometry) {
  sqlite3* db = OpenExisting(path);
  std::vector<std::pair<uint32_t, uint32_t>> out;
  try {
    Statement s(db,
                std::string("SELECT rows, data FROM ") +
                    (two_view_geometry ? "two_view_geometries" : "matches") + " WHERE pair_id = ?;",
                path);
    s.Int(1, static_cast<int64_t>(PairId(image1, image2)));
    if (s.Step()) {
      const int64_t rows = sqlite3_column_int64(s.get(), 0);
      if (sqlite3_column_bytes(s.get(), 1) != rows * 2 * static_cast<int64_t>(sizeof(uint32_t))) {
        throw Error(path + ": matches of images " + std::to_string(image1) + ", " +
                    std::to_string(image2) + " are malformed");
      }
      const uint32_t* data = static_cast<const uint32_t*>(sqlite3_column_blob(s.get(), 1));
      for (int64_t r = 0; r < rows; ++r) out.emplace_back(data[2 * r], data[2 * r + 1]);
    }
  } catch (...) {
    sqlite3_close_v2(db);
    throw;
  }
  sqlite3_close_v2(db);
  return out;
}

}  // namespace aerograsp
