// A strict, fast reader of rigcal's CSV files (internal to the io module).
//
// Format: line 1 a header starting with '#' that must match the expected
// column names and units (whitespace and case ignored); then one record per
// line, comma-separated, exactly the header's number of fields, no blank
// lines (a final newline and CRLF line ends are accepted). Every problem is an
// InputError "file: line N: what". Numbers are parsed with std::from_chars
// (exact, locale-free) on the whole file read at once.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace rigcal {
namespace io_internal {

class CsvReader {
 public:
  // Reads the whole file; `origin` says where the file was named (e.g.
  // "problem.yaml key imu.file") for the message when it cannot be opened.
  CsvReader(const std::string& path, const std::string& expected_header, const std::string& origin);

  // Advances to the next record; false at the end of the file. Throws on a
  // blank line or a wrong number of fields.
  bool Next();
  // Upper bound of the records left (for reserving memory).
  size_t RemainingLines() const;
  int line() const { return line_; }
  long records() const { return records_; }
  const std::string& path() const { return path_; }

  // Field i of the current record.
  int64_t Int(int i) const;
  double Double(int i) const;  // finite only

  [[noreturn]] void Fail(const std::string& what) const;  // at the current line

 private:
  std::string path_;
  std::string text_;
  size_t pos_ = 0;
  int line_ = 0;
  long records_ = 0;
  int columns_ = 0;
  std::vector<std::string_view> fields_;
};

}  // namespace io_internal
}  // namespace rigcal
