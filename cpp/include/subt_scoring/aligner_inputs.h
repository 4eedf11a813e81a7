// Readers for the frame aligner's two input files. Header-only, no ROS.
//
// Fiducial ground truth (darpa frame, metres), one surveyed fiducial a line:
//   fiducial_<tag id> x y z
// e.g. "fiducial_4 0.5821 1.6848 0.501".
//
// Coded-artifacts file, 12 columns a line:
//   label time u v image_frame xc yc zc report_frame xb yb zb
// time: ROS time in seconds with up to 9 decimals (e.g. 1566248117.513248);
// (u, v): pixel; (xc, yc, zc): the point in image_frame; (xb, yb, zb): the same point
// in report_frame. Lines whose label starts with "fiducial_" are fiducial
// observations (the label must then be fiducial_<tag id>); other lines are artifact
// reports, checked the same way but otherwise of no interest to the aligner.
//
// Both: columns are separated by whitespace; '#' starts a comment (whole line or after
// the data); blank lines are skipped; CRLF line ends are accepted. <tag id> is a
// non-negative decimal integer without leading zeros, so label and id correspond
// one to one.
//
// Any malformed line, a missing or unreadable file throws InputError. Its what() is
//   <path>:<line>: <problem> (expected <n> columns '<columns>'): "<line as read>"
// or, for a wrong column count,
//   <path>:<line>: expected <n> columns '<columns>', got <k>: "<line as read>"
// or, for a file that cannot be read,
//   <path>: cannot read <what> file: <reason>
// with <line> 1-based.
#ifndef SUBT_SCORING_ALIGNER_INPUTS_H
#define SUBT_SCORING_ALIGNER_INPUTS_H

#include <Eigen/Core>

#include <sys/stat.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <istream>
#include <limits>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace subt_scoring
{

class InputError : public std::runtime_error
{
public:
  explicit InputError(const std::string& what) : std::runtime_error(what) {}
};

// A time parsed exactly from its decimal text: sec + nsec * 1e-9 seconds, in the
// range of ros::Time (sec fits in uint32, 0 <= nsec < 1e9).
struct Stamp
{
  uint32_t sec = 0;
  uint32_t nsec = 0;
  bool operator<(const Stamp& o) const { return sec != o.sec ? sec < o.sec : nsec < o.nsec; }
  bool operator==(const Stamp& o) const { return sec == o.sec && nsec == o.nsec; }
  bool operator!=(const Stamp& o) const { return !(*this == o); }
};

// One line of the fiducial ground truth file.
struct SurveyedFiducial
{
  std::string label;  // fiducial_<id>
  int id = 0;
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  // darpa frame, metres
  int line = 0;                                        // 1-based line in the file
};

struct FiducialSurvey
{
  std::string path;
  std::vector<SurveyedFiducial> fiducials;  // file order
  std::map<std::string, std::size_t> index;  // label -> position in fiducials

  const SurveyedFiducial* find(const std::string& label) const
  {
    const auto it = index.find(label);
    return it == index.end() ? nullptr : &fiducials[it->second];
  }
};

// One line of the coded-artifacts file.
struct CodedReport
{
  std::string label;
  Stamp time;
  double u = 0.0, v = 0.0;
  std::string image_frame;
  Eigen::Vector3d image_point = Eigen::Vector3d::Zero();  // xc yc zc, in image_frame
  std::string report_frame;
  Eigen::Vector3d report_point = Eigen::Vector3d::Zero();  // xb yb zb, in report_frame
  bool is_fiducial = false;                                // label starts with fiducial_
  int fiducial_id = -1;                                    // tag id when is_fiducial
  int line = 0;                                            // 1-based line in the file
};

constexpr const char* kFiducialColumns = "label x y z";
constexpr const char* kArtifactColumns = "label time u v image_frame xc yc zc report_frame xb yb zb";
constexpr const char* kFiducialPrefix = "fiducial_";

namespace detail
{

// Where a line came from and what it should have held, for error messages.
struct LineContext
{
  const std::string& path;
  int line;
  const std::string& text;  // the line as read, without its line end
  int n_columns;
  const char* columns;

  [[noreturn]] void fail(const std::string& problem) const
  {
    std::ostringstream msg;
    msg << path << ":" << line << ": " << problem << " (expected " << n_columns << " columns '" << columns
        << "'): \"" << text << "\"";
    throw InputError(msg.str());
  }

  [[noreturn]] void failCount(std::size_t got) const
  {
    std::ostringstream msg;
    msg << path << ":" << line << ": expected " << n_columns << " columns '" << columns << "', got " << got << ": \""
        << text << "\"";
    throw InputError(msg.str());
  }
};

inline std::string columnName(const char* columns, std::size_t index)
{
  std::istringstream names(columns);
  std::string name;
  for (std::size_t i = 0; i <= index && (names >> name); ++i)
  {
  }
  return name;
}

// Splits off the comment and the line end, then splits on whitespace.
inline std::vector<std::string> splitColumns(const std::string& text)
{
  std::string data = text.substr(0, text.find('#'));
  std::vector<std::string> out;
  std::size_t i = 0;
  const char* space = " \t\r\n\f\v";
  while (true)
  {
    i = data.find_first_not_of(space, i);
    if (i == std::string::npos)
      break;
    const std::size_t end = data.find_first_of(space, i);
    out.push_back(data.substr(i, end == std::string::npos ? std::string::npos : end - i));
    if (end == std::string::npos)
      break;
    i = end;
  }
  return out;
}

inline bool isDigit(char c) { return c >= '0' && c <= '9'; }

// A decimal floating-point literal: [+-] digits [. digits] [e [+-] digits], with at
// least one digit before or after the point. (strtod alone would also take "nan",
// "inf", hex floats and trailing garbage.)
inline bool isDecimalNumber(const std::string& s)
{
  std::size_t i = 0;
  if (i < s.size() && (s[i] == '+' || s[i] == '-'))
    ++i;
  std::size_t digits = 0;
  while (i < s.size() && isDigit(s[i]))
    ++i, ++digits;
  if (i < s.size() && s[i] == '.')
  {
    ++i;
    while (i < s.size() && isDigit(s[i]))
      ++i, ++digits;
  }
  if (digits == 0)
    return false;
  if (i < s.size() && (s[i] == 'e' || s[i] == 'E'))
  {
    ++i;
    if (i < s.size() && (s[i] == '+' || s[i] == '-'))
      ++i;
    std::size_t exp_digits = 0;
    while (i < s.size() && isDigit(s[i]))
      ++i, ++exp_digits;
    if (exp_digits == 0)
      return false;
  }
  return i == s.size();
}

inline double parseNumber(const LineContext& ctx, const std::vector<std::string>& cols, std::size_t index)
{
  const std::string& s = cols[index];
  const std::string name = columnName(ctx.columns, index);
  if (!isDecimalNumber(s))
    ctx.fail("column " + std::to_string(index + 1) + " '" + name + "' is not a finite decimal number: '" + s + "'");
  const double value = std::strtod(s.c_str(), nullptr);
  if (!std::isfinite(value))
    ctx.fail("column " + std::to_string(index + 1) + " '" + name + "' is out of range: '" + s + "'");
  return value;
}

// "<sec>[.<frac>]" with at most 9 fractional digits, parsed exactly (no double).
inline Stamp parseStamp(const LineContext& ctx, const std::vector<std::string>& cols, std::size_t index)
{
  const std::string& s = cols[index];
  auto bad = [&](const std::string& why) {
    ctx.fail("column " + std::to_string(index + 1) + " '" + columnName(ctx.columns, index) + "' " + why + ": '" + s +
             "'");
  };
  const std::size_t dot = s.find('.');
  const std::string whole = s.substr(0, dot);
  const std::string frac = dot == std::string::npos ? std::string() : s.substr(dot + 1);
  if (whole.empty())
    bad("is not a time in seconds (digits, optionally '.' and up to 9 decimals)");
  for (char c : whole)
    if (!isDigit(c))
      bad("is not a time in seconds (digits, optionally '.' and up to 9 decimals)");
  for (char c : frac)
    if (!isDigit(c))
      bad("is not a time in seconds (digits, optionally '.' and up to 9 decimals)");
  if (frac.size() > 9)
    bad("has more than 9 decimals (nanosecond resolution)");
  uint64_t sec = 0;
  for (char c : whole)
  {
    sec = sec * 10 + static_cast<uint64_t>(c - '0');
    if (sec > std::numeric_limits<uint32_t>::max())
      bad("is out of the range of ros::Time");
  }
  uint32_t nsec = 0;
  for (std::size_t i = 0; i < 9; ++i)
    nsec = nsec * 10 + (i < frac.size() ? static_cast<uint32_t>(frac[i] - '0') : 0u);
  Stamp stamp;
  stamp.sec = static_cast<uint32_t>(sec);
  stamp.nsec = nsec;
  return stamp;
}

// The tag id of "fiducial_<id>", or fails.
inline int parseFiducialLabel(const LineContext& ctx, const std::string& label)
{
  const std::string prefix(kFiducialPrefix);
  const std::string digits = label.compare(0, prefix.size(), prefix) == 0 ? label.substr(prefix.size()) : "";
  bool ok = !digits.empty() && digits.size() <= 9 && (digits.size() == 1 || digits[0] != '0');
  for (char c : digits)
    ok = ok && isDigit(c);
  if (!ok)
    ctx.fail("fiducial label '" + label + "' is not of the form fiducial_<tag id> (a non-negative integer "
             "without leading zeros)");
  return std::stoi(digits);
}

inline std::string readError(const std::string& path, const char* what, const std::string& reason)
{
  return path + ": cannot read " + what + " file: " + reason;
}

// Calls on_line(line_number, text) for every line of the file (line end stripped).
template <typename OnLine>
void forEachLine(const std::string& path, const char* what, OnLine on_line)
{
  if (path.empty())
    throw InputError(readError(path, what, "empty path"));
  struct stat info;
  if (::stat(path.c_str(), &info) != 0)
    throw InputError(readError(path, what, std::strerror(errno)));
  if (!S_ISREG(info.st_mode))
    throw InputError(readError(path, what, "not a regular file"));
  errno = 0;
  std::ifstream in(path, std::ios::binary);
  if (!in.is_open())
    throw InputError(readError(path, what, errno != 0 ? std::strerror(errno) : "cannot open"));
  std::string text;
  int line = 0;
  while (std::getline(in, text))
  {
    ++line;
    if (!text.empty() && text.back() == '\r')
      text.pop_back();
    on_line(line, text);
  }
  if (in.bad())
    throw InputError(readError(path, what, "read error after line " + std::to_string(line)));
}

}  // namespace detail

// Parses the fiducial ground truth; throws InputError (see the top of this file).
// Also rejects a label given twice. An empty file gives an empty survey.
inline FiducialSurvey readFiducialSurvey(const std::string& path)
{
  FiducialSurvey survey;
  survey.path = path;
  detail::forEachLine(path, "fiducial ground truth", [&](int line, const std::string& text) {
    const std::vector<std::string> cols = detail::splitColumns(text);
    if (cols.empty())
      return;
    const detail::LineContext ctx{ path, line, text, 4, kFiducialColumns };
    if (cols.size() != 4)
      ctx.failCount(cols.size());
    SurveyedFiducial f;
    f.label = cols[0];
    f.id = detail::parseFiducialLabel(ctx, f.label);
    for (int k = 0; k < 3; ++k)
      f.position(k) = detail::parseNumber(ctx, cols, 1 + k);
    f.line = line;
    if (const SurveyedFiducial* first = survey.find(f.label))
      ctx.fail("duplicate fiducial label '" + f.label + "', first given on line " + std::to_string(first->line));
    survey.index[f.label] = survey.fiducials.size();
    survey.fiducials.push_back(f);
  });
  return survey;
}

// Parses a coded-artifacts file, all lines (fiducial observations and artifact
// reports) in file order; throws InputError (see the top of this file).
inline std::vector<CodedReport> readCodedArtifacts(const std::string& path)
{
  std::vector<CodedReport> reports;
  detail::forEachLine(path, "coded-artifacts", [&](int line, const std::string& text) {
    const std::vector<std::string> cols = detail::splitColumns(text);
    if (cols.empty())
      return;
    const detail::LineContext ctx{ path, line, text, 12, kArtifactColumns };
    if (cols.size() != 12)
      ctx.failCount(cols.size());
    CodedReport r;
    r.label = cols[0];
    r.time = detail::parseStamp(ctx, cols, 1);
    r.u = detail::parseNumber(ctx, cols, 2);
    r.v = detail::parseNumber(ctx, cols, 3);
    r.image_frame = cols[4];
    for (int k = 0; k < 3; ++k)
      r.image_point(k) = detail::parseNumber(ctx, cols, 5 + k);
    r.report_frame = cols[8];
    for (int k = 0; k < 3; ++k)
      r.report_point(k) = detail::parseNumber(ctx, cols, 9 + k);
    r.is_fiducial = r.label.compare(0, std::strlen(kFiducialPrefix), kFiducialPrefix) == 0;
    if (r.is_fiducial)
      r.fiducial_id = detail::parseFiducialLabel(ctx, r.label);
    r.line = line;
    reports.push_back(r);
  });
  return reports;
}

// The fiducial observations of a coded-artifacts file, sorted by (time, file order).
inline std::vector<CodedReport> fiducialObservations(const std::vector<CodedReport>& reports)
{
  std::vector<CodedReport> out;
  for (const CodedReport& r : reports)
    if (r.is_fiducial)
      out.push_back(r);
  std::stable_sort(out.begin(), out.end(),
                   [](const CodedReport& a, const CodedReport& b) { return a.time < b.time; });
  return out;
}

}  // namespace subt_scoring

#endif  // SUBT_SCORING_ALIGNER_INPUTS_H
