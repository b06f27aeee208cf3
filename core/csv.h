#pragma once
// CSV reading and writing. The reader is strict: a malformed line (wrong field count,
// non-numeric field) raises InputError naming file, line and column; empty and "nan" fields
// read as NaN (unusable sample, not an error). Lines starting with '#' before the header are
// metadata "key = value"; other '#' lines and blank lines are skipped. CRLF line ends are fine.
// Errors read "FILE:LINE: column J (name): ...", with 1-based line and column numbers.

#include <cstdio>
#include <map>
#include <string>
#include <vector>

namespace digihyd {

struct CsvTable {
  std::string file;
  std::map<std::string, std::string> metadata;  // from "# key = value" lines
  std::vector<std::string> columns;
  std::vector<std::vector<double>> rows;           // rows[i][j]: file line row_lines[i]
  std::vector<int> row_lines;                      // 1-based file line of each row
  int header_line = 0;                             // 1-based line of the header
  int ColumnIndex(const std::string& name) const;  // -1 if absent
  int LineOfRow(std::size_t row) const {
    return row < row_lines.size() ? row_lines[row] : header_line + 1 + static_cast<int>(row);
  }
};

// Throws InputError on unreadable file, empty file, truncated last line (no newline and wrong
// field count), wrong field count, non-numeric field.
CsvTable ReadCsvFile(const std::string& path);
CsvTable ParseCsv(const std::string& text, const std::string& name);

// Streaming writer with fixed columns; formats numbers with %.9g (NaN as "nan"). No allocation
// per row once constructed (the row buffer is reused). Throws InputError if the file cannot be
// opened, and from Close() if a write failed; the destructor closes silently.
class CsvWriter {
 public:
  CsvWriter(const std::string& path, std::vector<std::string> columns,
            const std::vector<std::string>& comment_lines = {});
  ~CsvWriter();
  CsvWriter(const CsvWriter&) = delete;
  CsvWriter& operator=(const CsvWriter&) = delete;
  void WriteRow(const double* values);  // columns().size() values
  const std::vector<std::string>& columns() const { return columns_; }
  void Close();

 private:
  std::FILE* f_ = nullptr;
  std::vector<std::string> columns_;
  std::string path_;
  std::vector<char> row_buffer_;  // sized once for the widest possible row
};

}  // namespace digihyd
