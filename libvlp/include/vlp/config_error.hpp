#pragma once
// Bad configuration is rejected once, at start-up, with a message that names the
// file, the line and the key. Per-sample problems never throw: they are statuses.
#include <cstddef>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <string_view>

namespace vlp {

class ConfigError : public std::runtime_error {
 public:
  // line 0 means "no line" (e.g. a value given on the command line).
  ConfigError(std::string file, int line, std::string key, const std::string& message)
      : std::runtime_error(format(file, line, key, message)),
        file_(std::move(file)), line_(line), key_(std::move(key)), message_(message) {}

  const std::string& file() const noexcept { return file_; }
  int line() const noexcept { return line_; }
  const std::string& key() const noexcept { return key_; }
  const std::string& message() const noexcept { return message_; }  // without file, line, key

 private:
  static std::string format(const std::string& file, int line, const std::string& key,
                            const std::string& message) {
    std::string s = file;
    if (line > 0) s += ":" + std::to_string(line);
    s += ": ";
    if (!key.empty()) s += "'" + key + "': ";
    return s + message;
  }
  std::string file_;
  int line_;
  std::string key_;
  std::string message_;
};

// A value as a message shows it: quoted, its bytes outside printable ASCII (a CR, a NUL)
// as \xNN, cut short after max_chars characters.
inline std::string quoted(std::string_view s, std::size_t max_chars = 40) {
  std::string out = "'";
  std::size_t k = 0;
  for (; k < s.size() && out.size() <= max_chars; ++k) {
    const char c = s[k];
    if (c >= 0x20 && c < 0x7f) {
      out += c;
    } else {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\x%02X", static_cast<unsigned char>(c));
      out += buf;
    }
  }
  return out + (k < s.size() ? "...'" : "'");
}

}  // namespace vlp
