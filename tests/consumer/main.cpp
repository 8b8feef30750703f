// A program outside the rigcast tree: builds against the installed package and round-trips a
// take through the C3D writer and reader.
#include <rigcast/take/take_io.h>

#include <cstdio>
#include <string>

int main(int argc, char** argv) {
  if (argc != 2) return 2;
  rigcast::MarkerTake take = rigcast::make_empty_take({"A", "B"}, 3);
  take.rate_hz = 100;
  for (int f = 0; f < 3; ++f)
    for (int r = 0; r < 6; ++r) take.positions(r, f) = r + 10.0 * f;
  rigcast::update_validity(take);
  const std::string path = std::string(argv[1]) + "/consumer.c3d";
  if (auto s = rigcast::write_take(take, path); !s.ok()) {
    std::fprintf(stderr, "%s\n", s.message().c_str());
    return 1;
  }
  auto back = rigcast::read_take(path);
  if (!back.ok()) {
    std::fprintf(stderr, "%s\n", back.status().message().c_str());
    return 1;
  }
  if (back->positions != take.positions || back->names != take.names) return 1;
  std::printf("consumer: round trip ok (%d markers, %d frames)\n", back->marker_count(),
              back->frame_count());
  return 0;
}
