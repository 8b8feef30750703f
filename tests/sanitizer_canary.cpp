// Built only with RIGCAST_SANITIZE: shows that the test suite really runs under the sanitizers.
// `heap` reads past a heap block (AddressSanitizer must report it), `ub` overflows a signed int
// (UndefinedBehaviorSanitizer must report it). Either way the process should not get to exit 0.
#include <climits>
#include <cstdio>
#include <cstring>
#include <vector>

int main(int argc, char** argv) {
  volatile int n = argc > 2 ? 1 : 8;  // opaque to the optimiser
  if (argc > 1 && std::strcmp(argv[1], "heap") == 0) {
    std::vector<int> v(n);
    std::printf("%d\n", v.data()[n]);  // one past the end
  } else if (argc > 1 && std::strcmp(argv[1], "ub") == 0) {
    volatile int big = INT_MAX;
    std::printf("%d\n", big + n);  // signed overflow
  }
  return 0;
}
