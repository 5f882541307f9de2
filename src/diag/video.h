// Rollout videos: mp4 files that play in a browser (the diagnostics report embeds them with
// <video>), and the frame layout that shows what the policy saw and did at each step.
//
// Mp4Writer contract:
//  - Codec: the first encoder libavcodec has of H.264 (libx264: High profile, CRF 18), VP9
//    (libvpx-vp9), AV1 (libaom-av1), all yuv420p with BT.709 tags, limited range, one encoder
//    thread (the bytes depend only on the frames); MPEG-4 part 2 ("mpeg4") as the last resort,
//    which Chromium does NOT play. Debian's Chromium 156 (headless) decodes the first three in
//    mp4: videoWidth > 0, readyState 4, pixels drawn to a canvas match the input. codec() says
//    which one a writer uses.
//  - libav's log level is lowered from its default (info) to errors on first use, which hides
//    x264's per-file statistics; a level the program set itself is kept.
//  - Container: mp4 with faststart (the moov atom before mdat), constant frame rate `fps`.
//  - Frames are RGB uint8 (channels == 3), all exactly width × height. yuv420p needs even
//    dimensions: an odd width or height is padded by one column / row repeating the last one,
//    so the file is encoded_width() × encoded_height() (the caller's picture sits top-left).
//  - Atomic: frames go to "<path>.tmp.<pid>.<n>"; only Close() renames it onto `path` (after an
//    fsync). A writer destroyed without a successful Close() removes its temp file and leaves
//    whatever was at `path` untouched.
//  - Errors are core::Error naming the path (and the libav error string where libav failed):
//    a directory that is missing or unwritable (thrown by the constructor), a non-positive size
//    or fps, a frame of the wrong size or channel count (the writer stays usable), Close() with
//    no frames, Add or Close after Close. After a libav failure every later call throws.
//
// VideoFrame layout (width = Σ camera widths, height = max camera height + kVideoStripHeight,
// each rounded up to even): a dark label strip on top, the cameras side by side below it (in
// observation order, no gap). In the strip: the phase colour bar (cue yellow, empty grey, act
// green, other blue: as on contact sheets) and "T<step> <PHASE>" in eval::DrawText's font at
// scale 2, then `note` (e.g. an intervention's name) in orange; below them the 7 action
// components in equal columns, each a label (dx dy dz rx ry rz g) and a signed bar: a white
// centre line, a green bar to the right for a > 0, a red one to the left for a < 0, length
// |a| × half the track, a clipped to [-1, 1] (NaN draws nothing).
#pragma once

#include <memory>
#include <string>

#include "core/image.h"
#include "core/observation.h"

namespace muvla::diag {

class Mp4Writer {
 public:
  Mp4Writer(const std::string& path, int width, int height, int fps);
  ~Mp4Writer();  // without Close(): discards the temp file
  Mp4Writer(Mp4Writer&&) noexcept;
  Mp4Writer& operator=(Mp4Writer&&) noexcept;
  Mp4Writer(const Mp4Writer&) = delete;
  Mp4Writer& operator=(const Mp4Writer&) = delete;

  void Add(const core::Image& rgb_frame);  // throws Error on a frame of the wrong size
  void Close();  // flushes the encoder, finalises the file and moves it onto `path`

  const std::string& codec() const;  // the libavcodec encoder, e.g. "libx264"
  int encoded_width() const;         // width rounded up to even
  int encoded_height() const;        // height rounded up to even
  int frames() const;                // frames added so far

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Height of VideoFrame's label strip (pixels above the cameras).
constexpr int kVideoStripHeight = 36;

// One video frame for step `step` of an episode (see the layout above). `obs` needs at least
// one camera (RGB); throws Error otherwise.
core::Image VideoFrame(const core::Observation& obs, int step, const std::string& phase,
                       const core::Action& action, const std::string& note);

}  // namespace muvla::diag
