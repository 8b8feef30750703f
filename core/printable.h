// Text from files made safe to print: messages quote names and values read from damaged files,
// and a terminal (or a log parser) must still get valid UTF-8 on one line.
#pragma once

#include <string>
#include <string_view>

namespace rigcast {

// `s` with valid UTF-8 kept (overlong forms, surrogates and code points past U+10FFFF are not
// valid), and every other byte, and the control characters (below 0x20 but tab, and 0x7f), as
// \xNN; tab as \t.
std::string printable(std::string_view s);

// File text as a message quotes it: its first 40 bytes, printable, in single quotes, "..." when
// cut ("'m\xe9tres'").
std::string quoted(std::string_view s);

}  // namespace rigcast
