// H.264 MP4 encoding by an `ffmpeg` child process (Debian package): raw RGB24 frames are piped
// to its stdin; it writes <path>.tmp.<pid>.mp4, renamed to path by Finish() so that a reader
// never sees half a video. SIGPIPE is ignored process-wide once an encoder starts, so a dying
// ffmpeg turns into an error return instead of killing the run.
#pragma once

#include <sys/types.h>

#include <filesystem>
#include <memory>
#include <string>

namespace foresight::sim {

struct VideoOptions {
  int width = 640;   ///< [px], even (yuv420p)
  int height = 480;  ///< [px], even
  double fps = 25.0;
  std::string ffmpeg = "ffmpeg";  ///< program name (searched on PATH) or path
  int crf = 23;                   ///< x264 quality (lower = better)
  std::string preset = "veryfast";
  bool IsValid(std::string* error) const;
};

class VideoEncoder {
 public:
  /// Starts ffmpeg. Returns null with *error ("ffmpeg not found on PATH ...") on failure.
  static std::unique_ptr<VideoEncoder> Start(const std::filesystem::path& path,
                                             const VideoOptions& options, std::string* error);
  /// Kills ffmpeg and removes the temporary file if Finish() was not called.
  ~VideoEncoder();
  VideoEncoder(const VideoEncoder&) = delete;
  VideoEncoder& operator=(const VideoEncoder&) = delete;

  /// Writes one frame of width x height x 3 bytes (top row first). False with *error if ffmpeg
  /// has gone away.
  bool WriteFrame(const unsigned char* rgb, std::string* error);
  /// Closes the pipe, waits for ffmpeg and renames the file into place. False with *error if
  /// ffmpeg failed (the temporary file is removed).
  bool Finish(std::string* error);

  int frames_written() const { return frames_written_; }
  const std::filesystem::path& path() const { return path_; }

 private:
  VideoEncoder() = default;
  std::filesystem::path path_, temp_path_;
  VideoOptions options_;
  pid_t pid_ = -1;
  int fd_ = -1;
  int frames_written_ = 0;
  bool finished_ = false;
};

}  // namespace foresight::sim
