#pragma once
// The results of a study on disk: JSON Lines in one folder, appended one finished job at a time
// with a single write() each, so a killed study loses at most the jobs in flight.
//
//   results.jsonl            written by a study run as one process
//   results.rank<R>.jsonl    written by rank R of a study run under mpirun
//
// Every part starts with a header line {"format": "digihyd-study-results/1", "study": {...}}
// naming what the study is (command, configuration fingerprint, cycles, ...); a resumed study
// must carry the same header. Then one record per finished job:
//
//   {"id": "...", "status": "ok", "point": {...}, "overrides": {"k": "v"}, "cycles": 20,
//    "wall_s": 0.41, "result": {...}}
//   {"id": "...", "status": "failed", ..., "error": "message"}
//
// Reading merges every part. An unterminated last line (a write cut short by a kill) is
// ignored, and truncated away when that part is opened for appending again. The same id twice
// keeps the first record.

#include <map>
#include <mutex>
#include <string>

#include <nlohmann/json.hpp>

namespace digihyd {

struct JobRecord {
  std::string id;
  bool ok = false;
  std::string error;      // when failed
  nlohmann::json result;  // when ok
  nlohmann::json line;    // the whole record as stored
};

class ResultStore {
 public:
  static constexpr const char* kFormat = "digihyd-study-results/1";

  // `dir` need not exist yet (OpenPart creates it).
  ResultStore(std::string dir, nlohmann::json header);
  ~ResultStore();
  ResultStore(const ResultStore&) = delete;
  ResultStore& operator=(const ResultStore&) = delete;

  const std::string& dir() const { return dir_; }
  // File name of the part written by rank `rank` of `size`.
  static std::string PartName(int rank, int size);
  // True when the folder holds any part.
  bool HasParts() const;

  // Every record of every part, by id. Throws InputError (FILE:LINE: ...) for a malformed
  // complete line, a part without the header, or a header other than this study's.
  std::map<std::string, JobRecord> ReadAll() const;

  // Opens (creating the folder and the file with its header) the part of rank `rank` of
  // `size` for appending. Throws InputError when it cannot.
  void OpenPart(int rank, int size);
  // Appends one record as one line (thread-safe). Throws std::runtime_error on a write error.
  void Append(const nlohmann::json& record);
  const std::string& part_path() const { return part_path_; }

  // A record from its stored line; false when it is not one (no id or status).
  static bool ParseRecord(const nlohmann::json& line, JobRecord* out);

 private:
  std::string dir_;
  nlohmann::json header_;
  std::string part_path_;
  int fd_ = -1;
  std::mutex mutex_;
};

}  // namespace digihyd
