#include "csv_reader.h"

#include <sys/stat.h>

#include <cctype>
#include <charconv>
#include <type_traits>
#include <cmath>
#include <cstdio>
#include <cstring>

#include "rigcal/core/error.h"

namespace rigcal {
namespace io_internal {

namespace {

std::string Normalize(std::string_view s) {
  std::string out;
  for (const char c : s)
    if (!std::isspace(static_cast<unsigned char>(c))) out += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
  return s;
}

}  // namespace

CsvReader::CsvReader(const std::string& path, const std::string& expected_header, const std::string& origin)
    : path_(path) {
  // Checked before opening: opening a FIFO for reading blocks until a writer comes.
  struct stat pre;
  if (stat(path.c_str(), &pre) == 0 && !S_ISREG(pre.st_mode))
    throw InputError(path, "",
                     std::string("cannot read the file: ") + (S_ISDIR(pre.st_mode) ? "is a folder" : "not a regular file") +
                         " (named in " + origin + ")");
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) throw InputError(path, "", "cannot open file (missing or unreadable; named in " + origin + ")");
  struct stat st;
  if (fstat(fileno(f), &st) != 0 || !S_ISREG(st.st_mode)) {
    std::fclose(f);
    throw InputError(path, "", "cannot read the file (not a regular file; named in " + origin + ")");
  }
  text_.reserve(static_cast<size_t>(st.st_size));
  char buf[1 << 16];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof(buf), f)) > 0) text_.append(buf, n);
  const bool err = std::ferror(f);
  std::fclose(f);
  if (err) throw InputError(path, "", "cannot read the file (unreadable, or a folder; named in " + origin + ")");

  columns_ = 1;
  for (const char c : expected_header) columns_ += (c == ',');
  // Header.
  line_ = 1;
  const size_t end = text_.find('\n');
  std::string_view header(text_.data(), end == std::string::npos ? text_.size() : end);
  header = Trim(header);
  if (header.empty()) Fail("missing header (expected '" + expected_header + "')");
  if (header.front() != '#' || Normalize(header) != Normalize(expected_header))
    Fail("wrong header '" + std::string(header) + "' (expected '" + expected_header + "')");
  pos_ = end == std::string::npos ? text_.size() : end + 1;
  fields_.reserve(columns_);
}

size_t CsvReader::RemainingLines() const {
  size_t n = 0;
  for (const char* p = text_.data() + pos_; (p = static_cast<const char*>(std::memchr(p, '\n', text_.data() + text_.size() - p)));
       ++p)
    ++n;
  return n + 1;
}

void CsvReader::Fail(const std::string& what) const { throw InputError(path_, "line " + std::to_string(line_), what); }

bool CsvReader::Next() {
  if (pos_ >= text_.size()) return false;
  ++line_;
  const char* begin = text_.data() + pos_;
  const char* nl = static_cast<const char*>(std::memchr(begin, '\n', text_.size() - pos_));
  const char* end = nl ? nl : text_.data() + text_.size();
  pos_ = nl ? (nl - text_.data()) + 1 : text_.size();
  std::string_view rec(begin, end - begin);
  // A record of rigcal's CSV files is under 200 bytes; a line beyond 64 kB is a corrupt or binary file.
  constexpr size_t kMaxLineBytes = 65536;
  if (rec.size() > kMaxLineBytes)
    Fail("a line of " + std::to_string(rec.size()) + " bytes (at most " + std::to_string(kMaxLineBytes) +
         "): a corrupt or binary file?");
  if (!rec.empty() && rec.back() == '\r') rec.remove_suffix(1);
  if (Trim(rec).empty()) Fail("blank line (no blank lines are allowed inside a CSV file)");
  fields_.clear();
  size_t start = 0;
  while (true) {
    const size_t comma = rec.find(',', start);
    if (comma == std::string_view::npos) {
      fields_.push_back(Trim(rec.substr(start)));
      break;
    }
    fields_.push_back(Trim(rec.substr(start, comma - start)));
    start = comma + 1;
  }
  if (static_cast<int>(fields_.size()) != columns_)
    Fail("expected " + std::to_string(columns_) + " comma-separated fields, got " + std::to_string(fields_.size()) +
         (static_cast<int>(fields_.size()) < columns_ ? " (truncated line?)" : ""));
  ++records_;
  return true;
}

namespace {

// Field i (text f) as a T by std::from_chars, a leading '+' allowed; csv.Fail names the field otherwise
// (`kind`: what it must be).
template <class T>
T ParseField(const CsvReader& csv, std::string_view f, int i, const char* kind) {
  const std::string field = "field " + std::to_string(i + 1);
  if (f.empty()) csv.Fail(field + " is empty");
  T v = 0;
  const char* b = f.data();
  if (*b == '+') ++b;
  const auto res = std::from_chars(b, f.data() + f.size(), v);
  if (std::is_integral_v<T> && res.ec == std::errc::result_out_of_range)
    csv.Fail(field + " '" + std::string(f) + "' is out of the int64 range");
  if (res.ec != std::errc() || res.ptr != f.data() + f.size()) csv.Fail(field + " '" + std::string(f) + "' is not " + kind);
  return v;
}

}  // namespace

int64_t CsvReader::Int(int i) const { return ParseField<int64_t>(*this, fields_[i], i, "an integer"); }

double CsvReader::Double(int i) const {
  const double v = ParseField<double>(*this, fields_[i], i, "a number");
  if (!std::isfinite(v))
    Fail("field " + std::to_string(i + 1) + " '" + std::string(fields_[i]) + "' is not finite (NaN/Inf)");
  return v;
}

}  // namespace io_internal
}  // namespace rigcal
