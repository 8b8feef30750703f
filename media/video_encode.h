// Rendered frames to a video file: H.264 MP4 through the system `ffmpeg` (raw RGB frames piped
// to its stdin, started with posix_spawnp, no shell) when it is installed, otherwise a
// directory of PNG frames (frame_00001.png, ...). Both appear whole or not at all: the MP4 is
// encoded to a temporary name and renamed, the PNG directory is filled under a temporary name
// and renamed.
#pragma once

#include <sys/types.h>

#include <cstdio>
#include <string>

#include "rigcast/core/status.h"
#include "rigcast/media/image.h"

namespace rigcast {

// True when an `ffmpeg` executable with the libx264 encoder is on PATH (checked once).
bool ffmpeg_available();

struct VideoOutput {
  std::string final_path;  // STEM.mp4 or the directory STEM
  std::string temp_path;
  bool mp4 = false;
  int width = 0, height = 0;
  int frames = 0;
  std::FILE* pipe = nullptr;  // ffmpeg's stdin (mp4)
  pid_t pid = -1;
  std::string log_path;  // ffmpeg's stderr
};

// Opens STEM.mp4 (mp4 = true; needs ffmpeg) or the PNG directory STEM. width and height must
// be even for H.264. rate_hz is the frame rate written into the MP4.
Expected<VideoOutput> open_video(const std::string& stem, int width, int height, double rate_hz,
                                 bool mp4);
Status write_frame(VideoOutput& video, const Image& frame);
// Finishes encoding and moves the result into place.
Status close_video(VideoOutput& video);
// Stops and removes everything written (after an error).
void abort_video(VideoOutput& video);
// Removes the temporary files and folders (.NAME.partialN, .NAME.partialN.log) that a killed
// run left in `dir`; returns how many entries were removed.
int remove_stale_partials(const std::string& dir);

}  // namespace rigcast
