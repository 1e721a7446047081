#pragma once
// Text for names and messages: UTF-8 checks (a name with bytes Python's
// strict decoder refuses must become a clear mp::Error, never a
// UnicodeDecodeError without the file's name) and numbers for messages.
#include <string>
#include <string_view>

namespace mp {

// The rules of Python's strict UTF-8 decoder (no overlongs, no surrogates).
bool valid_utf8(std::string_view s);

// `s` with every byte that is not part of valid UTF-8, and every control
// character, written as \xNN (safe to put into a message); at most
// `max_bytes` of `s` are shown, "..." marks the cut.
std::string printable(std::string_view s, size_t max_bytes = 80);

// "%g" with 6 digits (std::to_string writes 10000.000000, and 1e300 with 301 digits).
std::string short_number(double value);

}  // namespace mp
