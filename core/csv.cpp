#include "core/csv.h"

#include <fmt/format.h>

#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <string_view>

#include "core/config.h"
#include "core/number_format.h"

namespace digihyd {

namespace {

std::string_view TrimField(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) {
    s.remove_suffix(1);
  }
  return s;
}

std::string_view Unquote(std::string_view s) {
  if (s.size() >= 2 && s.front() == '"' && s.back() == '"') return s.substr(1, s.size() - 2);
  return s;
}

bool IsNanSpelling(std::string_view s) {
  return s.size() == 3 && (s[0] == 'n' || s[0] == 'N') && (s[1] == 'a' || s[1] == 'A') &&
         (s[2] == 'n' || s[2] == 'N');
}

// A numeric field; empty or "nan" is NaN. Returns false when not a finite number.
bool ParseField(std::string_view s, double* out) {
  s = TrimField(s);
  if (s.empty() || IsNanSpelling(s)) {
    *out = std::numeric_limits<double>::quiet_NaN();
    return true;
  }
  if (s.front() == '+') s.remove_prefix(1);
  if (s.empty()) return false;
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), *out);
  return ec == std::errc() && ptr == s.data() + s.size() && std::isfinite(*out);
}

std::size_t CountFields(std::string_view line) {
  std::size_t n = 1;
  for (char c : line) n += (c == ',');
  return n;
}

}  // namespace

int CsvTable::ColumnIndex(const std::string& name) const {
  for (std::size_t i = 0; i < columns.size(); ++i) {
    if (columns[i] == name) return static_cast<int>(i);
  }
  return -1;
}

CsvTable ReadCsvFile(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    throw InputError(fmt::format("{}: cannot read CSV file (a directory)", path));
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(fmt::format("{}: cannot read CSV file", path));
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw InputError(fmt::format("{}: cannot read CSV file", path));
  return ParseCsv(ss.str(), path);
}

CsvTable ParseCsv(const std::string& text, const std::string& name) {
  CsvTable table;
  table.file = name;
  if (text.empty()) throw InputError(fmt::format("{}: empty file (expected a CSV header)", name));

  const std::string_view all(text);
  std::size_t pos = 0;
  int line_no = 0;
  bool header_seen = false;
  std::vector<double> row;
  while (pos < all.size()) {
    const std::size_t nl = all.find('\n', pos);
    const bool has_newline = nl != std::string_view::npos;
    std::string_view line = all.substr(pos, has_newline ? nl - pos : std::string_view::npos);
    pos = has_newline ? nl + 1 : all.size();
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);  // CRLF

    const std::string_view trimmed = TrimField(line);
    if (trimmed.empty()) continue;  // blank lines carry nothing
    if (trimmed.front() == '#') {
      if (!header_seen) {
        // "# key = value" metadata; other comment lines are ignored.
        std::string_view body = trimmed.substr(1);
        const std::size_t eq = body.find('=');
        if (eq != std::string_view::npos) {
          const std::string key(TrimField(body.substr(0, eq)));
          if (!key.empty()) table.metadata[key] = std::string(TrimField(body.substr(eq + 1)));
        }
      }
      continue;
    }

    if (!header_seen) {
      header_seen = true;
      table.header_line = line_no;
      std::size_t start = 0;
      bool all_numeric = true;
      while (true) {
        const std::size_t comma = line.find(',', start);
        const std::string_view raw = line.substr(
            start, comma == std::string_view::npos ? std::string_view::npos : comma - start);
        const std::string_view field = Unquote(TrimField(raw));
        const int col = static_cast<int>(table.columns.size()) + 1;
        if (field.empty()) {
          throw InputError(
              fmt::format("{}:{}: column {}: empty column name in the header", name, line_no, col));
        }
        double dummy = 0.0;
        if (!ParseField(field, &dummy) || IsNanSpelling(field)) all_numeric = false;
        for (const std::string& c : table.columns) {
          if (c == field) {
            throw InputError(
                fmt::format("{}:{}: column {} ({}): duplicate column name", name, line_no, col, c));
          }
        }
        table.columns.emplace_back(field);
        if (comma == std::string_view::npos) break;
        start = comma + 1;
      }
      if (all_numeric) {
        throw InputError(
            fmt::format("{}:{}: missing header (the first line is numbers, expected column names)",
                        name, line_no));
      }
      row.resize(table.columns.size());
      continue;
    }

    // A data row.
    const std::size_t n_fields = CountFields(line);
    if (n_fields != table.columns.size()) {
      if (!has_newline) {
        throw InputError(
            fmt::format("{}:{}: truncated last line (no newline at the end, {} of {} fields)", name,
                        line_no, n_fields, table.columns.size()));
      }
      throw InputError(fmt::format("{}:{}: expected {} fields ({} ... {}), got {}", name, line_no,
                                   table.columns.size(), table.columns.front(),
                                   table.columns.back(), n_fields));
    }
    std::size_t start = 0;
    for (std::size_t j = 0; j < n_fields; ++j) {
      const std::size_t comma = line.find(',', start);
      const std::string_view field = line.substr(
          start, comma == std::string_view::npos ? std::string_view::npos : comma - start);
      if (!ParseField(field, &row[j])) {
        throw InputError(fmt::format("{}:{}: column {} ({}): non-numeric field '{}'", name, line_no,
                                     j + 1, table.columns[j], TrimField(field)));
      }
      start = comma + 1;
    }
    table.rows.push_back(row);
    table.row_lines.push_back(line_no);
  }
  if (!header_seen) {
    throw InputError(
        fmt::format("{}: empty file (no CSV header, only comments or blank lines)", name));
  }
  return table;
}

// ---------------------------------------------------------------------------------------------

CsvWriter::CsvWriter(const std::string& path, std::vector<std::string> columns,
                     const std::vector<std::string>& comment_lines)
    : columns_(std::move(columns)), path_(path) {
  if (columns_.empty()) throw InputError(fmt::format("{}: a CSV file needs columns", path));
  f_ = std::fopen(path.c_str(), "wb");
  if (f_ == nullptr) throw InputError(fmt::format("{}: cannot write CSV file", path));
  std::setvbuf(f_, nullptr, _IOFBF, 1 << 16);
  std::string head;
  for (const std::string& c : comment_lines) head += "# " + c + "\n";
  for (std::size_t i = 0; i < columns_.size(); ++i) {
    if (i) head += ',';
    head += columns_[i];
  }
  head += '\n';
  std::fwrite(head.data(), 1, head.size(), f_);
  // %.9g needs at most 16 characters plus the separator.
  row_buffer_.resize(columns_.size() * (kMaxFormattedDoubleChars + 1) + 2);
}

CsvWriter::~CsvWriter() {
  if (f_ != nullptr) std::fclose(f_);
}

void CsvWriter::WriteRow(const double* values) {
  if (f_ == nullptr) throw std::logic_error("CsvWriter::WriteRow after Close: " + path_);
  char* out = row_buffer_.data();
  for (std::size_t i = 0; i < columns_.size(); ++i) {
    if (i) *out++ = ',';
    const double v = values[i];
    if (std::isnan(v)) {
      *out++ = 'n';
      *out++ = 'a';
      *out++ = 'n';
    } else {
      out = FormatGeneral(v, 9, out);
    }
  }
  *out++ = '\n';
  std::fwrite(row_buffer_.data(), 1, static_cast<std::size_t>(out - row_buffer_.data()), f_);
}

void CsvWriter::Close() {
  if (f_ == nullptr) return;
  const bool write_error = std::ferror(f_) != 0;
  const bool close_error = std::fclose(f_) != 0;
  f_ = nullptr;
  if (write_error || close_error) {
    throw InputError(fmt::format("{}: error while writing CSV file", path_));
  }
}

}  // namespace digihyd
