#include "rigcast/media/video_encode.h"

#include <signal.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <vector>

#include "rigcast/core/subprocess.h"
#include "rigcast/media/png_image.h"

namespace rigcast {
namespace {

namespace fs = std::filesystem;

// Runs args with stdin from a new pipe (returned) or /dev/null, stderr (and, when asked,
// stdout) into log_path.
Expected<std::pair<pid_t, std::FILE*>> spawn_with_pipe(const std::vector<std::string>& args,
                                                       const std::string& log_path, bool want_pipe,
                                                       bool stdout_to_log = false) {
  SpawnOptions o;
  o.stdin_pipe = want_pipe;
  o.stderr_path = log_path;
  o.stdout_to_stderr = stdout_to_log;
  auto c = spawn(args, o);
  if (!c.ok()) return c.status();
  return std::make_pair(c->pid, c->stdin_pipe);
}

std::string first_line(const std::string& path) {
  std::ifstream f(path);
  std::string line;
  std::getline(f, line);
  return line;
}

std::string temp_name(const std::string& path) {
  std::random_device rd;
  const fs::path p(path);
  return (p.parent_path() / ("." + p.filename().string() + ".partial" + std::to_string(rd())))
      .string();
}

}  // namespace

int remove_stale_partials(const std::string& dir) {
  std::error_code ec;
  std::vector<fs::path> stale;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name.size() < 2 || name[0] != '.') continue;
    const size_t at = name.rfind(".partial");
    if (at == std::string::npos || at == 0) continue;
    std::string rest = name.substr(at + 8);
    if (rest.size() > 4 && rest.compare(rest.size() - 4, 4, ".log") == 0)
      rest.resize(rest.size() - 4);
    if (rest.empty() || rest.find_first_not_of("0123456789") != std::string::npos) continue;
    stale.push_back(it->path());
  }
  int removed = 0;
  for (const auto& p : stale) {
    std::error_code rm;
    if (fs::remove_all(p, rm) > 0 && !rm) ++removed;
  }
  return removed;
}

bool ffmpeg_available() {
  static const bool yes = [] {
    const std::string log = temp_name((fs::temp_directory_path() / "rigcast_ffmpeg").string());
    auto p = spawn_with_pipe({"ffmpeg", "-hide_banner", "-h", "encoder=libx264"}, log, false, true);
    bool ok = false;
    if (p.ok()) {
      ok = wait_exit(p->first) == 0;
      std::ifstream f(log);
      std::string all((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
      // An unknown encoder still exits 0: ffmpeg says so on stdout.
      ok = ok && all.find("Encoder libx264") != std::string::npos;
    }
    std::error_code ec;
    fs::remove(log, ec);
    return ok;
  }();
  return yes;
}

Expected<VideoOutput> open_video(const std::string& stem, int width, int height, double rate_hz,
                                 bool mp4) {
  VideoOutput v;
  v.mp4 = mp4;
  v.width = width;
  v.height = height;
  if (!(rate_hz > 0)) return InvalidInput(stem + ": frame rate: expected > 0");
  if (mp4) {
    if (width % 2 || height % 2)
      return InvalidInput(stem + ": H.264 needs an even width and height, found " +
                          std::to_string(width) + "x" + std::to_string(height));
    v.final_path = stem + ".mp4";
    v.temp_path = temp_name(v.final_path);
    v.log_path = v.temp_path + ".log";
    char rate[64];
    std::snprintf(rate, sizeof rate, "%.9g", rate_hz);
    // Ignoring SIGPIPE turns an ffmpeg that died early into a write error instead of killing us.
    signal(SIGPIPE, SIG_IGN);
    auto p = spawn_with_pipe(
        {"ffmpeg",     "-nostdin", "-hide_banner",
         "-loglevel",  "error",    "-y",
         "-f",         "rawvideo", "-pix_fmt",
         "rgb24",      "-s",       std::to_string(width) + "x" + std::to_string(height),
         "-framerate", rate,       "-i",
         "pipe:0",     "-c:v",     "libx264",
         "-preset",    "veryfast", "-crf",
         "16",         "-pix_fmt", "yuv420p",
         "-r",         rate,       "-movflags",
         "+faststart", "-f",       "mp4",
         v.temp_path},
        v.log_path, true);
    if (!p.ok()) return p.status();
    v.pid = p->first;
    v.pipe = p->second;
    if (!v.pipe) {
      abort_video(v);
      return IoError(stem + ": cannot write to ffmpeg");
    }
  } else {
    v.final_path = stem;
    v.temp_path = temp_name(stem);
    std::error_code ec;
    fs::create_directories(v.temp_path, ec);
    if (ec) return IoError(v.temp_path + ": cannot create directory: " + ec.message());
  }
  return v;
}

Status write_frame(VideoOutput& v, const Image& frame) {
  if (frame.width != v.width || frame.height != v.height)
    return Internal("video frame size changed");
  ++v.frames;
  if (v.mp4) {
    if (std::fwrite(frame.rgb.data(), 1, frame.rgb.size(), v.pipe) != frame.rgb.size())
      return IoError(v.final_path + ": ffmpeg stopped reading frames: " + first_line(v.log_path));
    return Status::Ok();
  }
  char name[32];
  std::snprintf(name, sizeof name, "frame_%05d.png", v.frames);
  return write_png(frame, (fs::path(v.temp_path) / name).string());
}

Status close_video(VideoOutput& v) {
  std::error_code ec;
  if (v.mp4) {
    const bool flushed = std::fclose(v.pipe) == 0;
    v.pipe = nullptr;
    const int rc = wait_exit(v.pid);
    v.pid = -1;
    if (!flushed || rc != 0) {
      const std::string why = first_line(v.log_path);
      abort_video(v);
      return IoError(v.final_path + ": ffmpeg failed (exit " + std::to_string(rc) + ")" +
                     (why.empty() ? "" : ": " + why));
    }
    fs::remove(v.log_path, ec);
    fs::rename(v.temp_path, v.final_path, ec);
  } else {
    fs::remove_all(v.final_path, ec);  // a previous rendering of the same comparison
    ec.clear();
    fs::rename(v.temp_path, v.final_path, ec);
  }
  if (ec) {
    abort_video(v);
    return IoError(v.final_path + ": cannot move into place: " + ec.message());
  }
  return Status::Ok();
}

void abort_video(VideoOutput& v) {
  if (v.pipe) {
    std::fclose(v.pipe);
    v.pipe = nullptr;
  }
  if (v.pid > 0) {
    kill(v.pid, SIGTERM);
    wait_exit(v.pid);
    v.pid = -1;
  }
  std::error_code ec;
  if (!v.temp_path.empty()) fs::remove_all(v.temp_path, ec);
  if (!v.log_path.empty()) fs::remove(v.log_path, ec);
}

}  // namespace rigcast
