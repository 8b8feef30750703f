#include "rigcast/core/printable.h"

#include <gtest/gtest.h>

namespace rigcast {
namespace {

TEST(Printable, KeepsValidUtf8AndEscapesTheRest) {
  EXPECT_EQ(printable("Chin_L1"), "Chin_L1");
  EXPECT_EQ(printable("Mund\xc3\xa4 \xe2\x82\xac \xf0\x9f\x98\x80"),
            "Mund\xc3\xa4 \xe2\x82\xac \xf0\x9f\x98\x80");
  EXPECT_EQ(printable("a\tb\nc\x7f"), "a\\tb\\x0ac\\x7f");
  EXPECT_EQ(printable("Ch\xe9n"), "Ch\\xe9n");                       // Latin-1
  EXPECT_EQ(printable("\xc3"), "\\xc3");                             // cut short
  EXPECT_EQ(printable("\xc0\xaf"), "\\xc0\\xaf");                    // overlong '/'
  EXPECT_EQ(printable("\xed\xa0\x80"), "\\xed\\xa0\\x80");           // a surrogate
  EXPECT_EQ(printable("\xf4\x90\x80\x80"), "\\xf4\\x90\\x80\\x80");  // past U+10FFFF
  EXPECT_EQ(printable(std::string_view("a\0b", 3)), "a\\x00b");
}

}  // namespace
}  // namespace rigcast
