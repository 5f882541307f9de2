// Mp4Writer and VideoFrame: encode synthetic frames, decode them back with libavformat /
// libavcodec and compare; the atomic-write and error contracts; the video frame's layout.
#include "diag/video.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/imgutils.h>
#include <libswscale/swscale.h>
}

#include "../common/temp_dir.h"
#include "core/error.h"
#include "core/files.h"

namespace muvla::diag {
namespace {

namespace fs = std::filesystem;

constexpr int kSquare = 12;  // the moving square's side
constexpr uint8_t kSquareRgb[3] = {255, 255, 255};

// Square of frame f: top-left corner.
int SquareX(int f) { return 4 + 6 * f; }
int SquareY(int f) { return 8 + 2 * f; }

// Frame f of a synthetic clip: a smooth gradient between two random colours (channels kept
// ≤ 200 so the white square stands out) and a white square moving right and down.
std::vector<core::Image> SyntheticFrames(int n, int width, int height, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> colour(20, 200);
  std::vector<core::Image> frames;
  for (int f = 0; f < n; ++f) {
    int a[3], b[3], c[3];
    for (int k = 0; k < 3; ++k) a[k] = colour(rng), b[k] = colour(rng), c[k] = colour(rng);
    core::Image img(height, width, 3);
    for (int y = 0; y < height; ++y) {
      for (int x = 0; x < width; ++x) {
        const double u = double(x) / (width - 1), v = double(y) / (height - 1);
        uint8_t* p = img.at(y, x);
        for (int k = 0; k < 3; ++k)
          p[k] = uint8_t(std::lround(a[k] * (1 - u) * (1 - v) + b[k] * u * (1 - v) + c[k] * v));
        if (x >= SquareX(f) && x < SquareX(f) + kSquare && y >= SquareY(f) &&
            y < SquareY(f) + kSquare)
          for (int k = 0; k < 3; ++k) p[k] = kSquareRgb[k];
      }
    }
    frames.push_back(std::move(img));
  }
  return frames;
}

struct Decoded {
  std::string codec;
  std::vector<core::Image> frames;
};

// Decodes every frame of `path` to RGB (BT.709, limited range, as Mp4Writer tags them).
Decoded Decode(const std::string& path) {
  Decoded out;
  AVFormatContext* fmt = nullptr;
  if (avformat_open_input(&fmt, path.c_str(), nullptr, nullptr) < 0) {
    ADD_FAILURE() << "cannot open " << path;
    return out;
  }
  EXPECT_GE(avformat_find_stream_info(fmt, nullptr), 0);
  const AVCodec* codec = nullptr;
  const int stream = av_find_best_stream(fmt, AVMEDIA_TYPE_VIDEO, -1, -1, &codec, 0);
  EXPECT_GE(stream, 0) << "no video stream in " << path;
  if (stream < 0) {
    avformat_close_input(&fmt);
    return out;
  }
  out.codec = codec->name;
  AVCodecContext* dec = avcodec_alloc_context3(codec);
  avcodec_parameters_to_context(dec, fmt->streams[stream]->codecpar);
  dec->thread_count = 1;
  EXPECT_EQ(avcodec_open2(dec, codec, nullptr), 0);
  AVPacket* pkt = av_packet_alloc();
  AVFrame* frame = av_frame_alloc();
  SwsContext* sws = nullptr;
  auto drain = [&] {
    while (avcodec_receive_frame(dec, frame) == 0) {
      if (sws == nullptr) {
        EXPECT_EQ(frame->format, AV_PIX_FMT_YUV420P);
        sws = sws_getContext(frame->width, frame->height, AVPixelFormat(frame->format),
                             frame->width, frame->height, AV_PIX_FMT_RGB24,
                             SWS_BICUBIC | SWS_ACCURATE_RND | SWS_FULL_CHR_H_INT, nullptr,
                             nullptr, nullptr);
        const int* bt709 = sws_getCoefficients(SWS_CS_ITU709);
        sws_setColorspaceDetails(sws, bt709, 0, bt709, 1, 0, 1 << 16, 1 << 16);
      }
      core::Image rgb(frame->height, frame->width, 3);
      uint8_t* planes[1] = {rgb.pixels.data()};
      const int strides[1] = {rgb.width * 3};
      sws_scale(sws, frame->data, frame->linesize, 0, frame->height, planes, strides);
      out.frames.push_back(std::move(rgb));
    }
  };
  while (av_read_frame(fmt, pkt) >= 0) {
    if (pkt->stream_index == stream) {
      EXPECT_EQ(avcodec_send_packet(dec, pkt), 0);
      drain();
    }
    av_packet_unref(pkt);
  }
  avcodec_send_packet(dec, nullptr);
  drain();
  sws_freeContext(sws);
  av_frame_free(&frame);
  av_packet_free(&pkt);
  avcodec_free_context(&dec);
  avformat_close_input(&fmt);
  return out;
}

// Mean absolute error over the top-left a.width × a.height of `b`.
double MeanAbsError(const core::Image& a, const core::Image& b) {
  double sum = 0;
  for (int y = 0; y < a.height; ++y)
    for (int x = 0; x < a.width; ++x)
      for (int k = 0; k < 3; ++k) sum += std::abs(int(a.at(y, x)[k]) - int(b.at(y, x)[k]));
  return sum / (double(a.width) * a.height * 3);
}

// Top-level mp4 box types in file order.
std::vector<std::string> TopLevelBoxes(const std::string& bytes) {
  std::vector<std::string> boxes;
  size_t pos = 0;
  while (pos + 8 <= bytes.size()) {
    uint64_t size = 0;
    for (int i = 0; i < 4; ++i) size = size << 8 | uint8_t(bytes[pos + i]);
    boxes.push_back(bytes.substr(pos + 4, 4));
    if (size == 1 && pos + 16 <= bytes.size()) {
      size = 0;
      for (int i = 8; i < 16; ++i) size = size << 8 | uint8_t(bytes[pos + i]);
    }
    if (size < 8) break;
    pos += size;
  }
  return boxes;
}

// The average x of the square's (near-white) pixels, or -1 without any.
double SquareCentreX(const core::Image& img) {
  double sum = 0;
  int n = 0;
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) {
      const uint8_t* p = img.at(y, x);
      if (p[0] > 235 && p[1] > 235 && p[2] > 235) sum += x, ++n;
    }
  return n > 0 ? sum / n : -1;
}

bool HasEncoder(const char* name) { return avcodec_find_encoder_by_name(name) != nullptr; }

TEST(Mp4WriterTest, RoundTripMatchesTheFrames) {
  const std::string dir = muvla::testing::ScratchDir("video_roundtrip");
  const std::string path = dir + "/clip.mp4";
  const int kFrames = 12, kWidth = 96, kHeight = 64;
  const std::vector<core::Image> frames = SyntheticFrames(kFrames, kWidth, kHeight, 7);
  Mp4Writer writer(path, kWidth, kHeight, 5);
  if (HasEncoder("libx264")) {
    EXPECT_EQ(writer.codec(), "libx264");
  }
  EXPECT_EQ(writer.encoded_width(), kWidth);
  EXPECT_EQ(writer.encoded_height(), kHeight);
  for (const core::Image& f : frames) writer.Add(f);
  EXPECT_EQ(writer.frames(), kFrames);
  EXPECT_FALSE(fs::exists(path)) << "the file appeared before Close()";
  writer.Close();
  ASSERT_TRUE(fs::exists(path));
  EXPECT_EQ(std::distance(fs::directory_iterator(dir), fs::directory_iterator()), 1)
      << "a temp file was left beside " << path;

  // faststart: ftyp, then moov before mdat
  const std::vector<std::string> boxes = TopLevelBoxes(core::ReadFile(path));
  ASSERT_FALSE(boxes.empty());
  EXPECT_EQ(boxes[0], "ftyp");
  const auto moov = std::find(boxes.begin(), boxes.end(), "moov");
  const auto mdat = std::find(boxes.begin(), boxes.end(), "mdat");
  ASSERT_NE(moov, boxes.end());
  ASSERT_NE(mdat, boxes.end());
  EXPECT_LT(moov - boxes.begin(), mdat - boxes.begin()) << "moov after mdat: no faststart";

  const Decoded d = Decode(path);
  if (writer.codec() == "libx264") {
    EXPECT_EQ(d.codec, "h264");
  }
  ASSERT_EQ(int(d.frames.size()), kFrames);
  constexpr double kTolerance = 3.0;  // mean |error| per channel, in 8-bit levels
  double worst = 0;
  int worst_frame = -1;
  for (int f = 0; f < kFrames; ++f) {
    ASSERT_EQ(d.frames[f].width, kWidth);
    ASSERT_EQ(d.frames[f].height, kHeight);
    const double err = MeanAbsError(frames[f], d.frames[f]);
    if (err > worst) worst = err, worst_frame = f;
    // in order: the square is where frame f put it (it moves 6 px a frame)
    EXPECT_NEAR(SquareCentreX(d.frames[f]), SquareX(f) + (kSquare - 1) / 2.0, 1.0)
        << "frame " << f << " is out of order";
  }
  EXPECT_LT(worst, kTolerance) << "worst frame " << worst_frame << ": mean |error| " << worst;
  std::printf("codec %s, worst mean |error| %.3f (frame %d), %zu bytes\n", writer.codec().c_str(),
              worst, worst_frame, size_t(fs::file_size(path)));
}

TEST(Mp4WriterTest, SameFramesGiveTheSameBytes) {
  const std::string dir = muvla::testing::ScratchDir("video_determinism");
  const std::vector<core::Image> frames = SyntheticFrames(6, 64, 48, 3);
  for (const char* name : {"/a.mp4", "/b.mp4"}) {
    Mp4Writer writer(dir + name, 64, 48, 5);
    for (const core::Image& f : frames) writer.Add(f);
    writer.Close();
  }
  EXPECT_EQ(core::ReadFile(dir + "/a.mp4"), core::ReadFile(dir + "/b.mp4"));
}

TEST(Mp4WriterTest, OddSizesArePaddedByRepeatingTheEdge) {
  const std::string dir = muvla::testing::ScratchDir("video_odd");
  const std::string path = dir + "/odd.mp4";
  const std::vector<core::Image> frames = SyntheticFrames(4, 33, 21, 11);
  Mp4Writer writer(path, 33, 21, 5);
  EXPECT_EQ(writer.encoded_width(), 34);
  EXPECT_EQ(writer.encoded_height(), 22);
  for (const core::Image& f : frames) writer.Add(f);
  writer.Close();
  const Decoded d = Decode(path);
  ASSERT_EQ(d.frames.size(), frames.size());
  for (size_t f = 0; f < frames.size(); ++f) {
    ASSERT_EQ(d.frames[f].width, 34);
    ASSERT_EQ(d.frames[f].height, 22);
    EXPECT_LT(MeanAbsError(frames[f], d.frames[f]), 4.0) << "frame " << f;
    // the padding column repeats column 32 (within coding error)
    for (int y = 0; y < 21; y += 5)
      for (int k = 0; k < 3; ++k)
        EXPECT_NEAR(d.frames[f].at(y, 33)[k], frames[f].at(y, 32)[k], 24) << f << " " << y;
  }
}

TEST(Mp4WriterTest, WrongFrameSizeIsAnErrorAndTheWriterStaysUsable) {
  const std::string dir = muvla::testing::ScratchDir("video_wrong_size");
  const std::string path = dir + "/w.mp4";
  Mp4Writer writer(path, 32, 32, 5);
  try {
    writer.Add(core::Image(16, 32, 3));
    FAIL() << "a 32×16 frame was accepted";
  } catch (const core::Error& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("32×16×3"), std::string::npos) << e.what();
  }
  EXPECT_THROW(writer.Add(core::Image(32, 32, 4)), core::Error);
  EXPECT_THROW(writer.Close(), core::Error) << "Close() with no frames";
  writer.Add(core::Image(32, 32, 3));
  writer.Close();
  EXPECT_TRUE(fs::exists(path));
  EXPECT_THROW(writer.Add(core::Image(32, 32, 3)), core::Error) << "Add after Close";
  EXPECT_THROW(Mp4Writer(dir + "/x.mp4", 0, 32, 5), core::Error);
  EXPECT_THROW(Mp4Writer(dir + "/x.mp4", 32, 32, 0), core::Error);
}

TEST(Mp4WriterTest, UnwritablePathIsAnErrorNamingIt) {
  const std::string path = "/nonexistent_muvla_dir/sub/clip.mp4";
  try {
    Mp4Writer writer(path, 32, 32, 5);
    FAIL() << "opened " << path;
  } catch (const core::Error& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("No such file or directory"), std::string::npos)
        << "the libav error string is missing: " << e.what();
  }
}

TEST(Mp4WriterTest, WithoutCloseNothingIsLeftAtThePath) {
  const std::string dir = muvla::testing::ScratchDir("video_abandoned");
  const std::vector<core::Image> frames = SyntheticFrames(3, 32, 32, 5);
  {
    Mp4Writer writer(dir + "/new.mp4", 32, 32, 5);
    for (const core::Image& f : frames) writer.Add(f);
  }
  EXPECT_FALSE(fs::exists(dir + "/new.mp4"));
  // an existing file is left as it was
  core::WriteFileAtomic(dir + "/old.mp4", "old bytes");
  {
    Mp4Writer writer(dir + "/old.mp4", 32, 32, 5);
    writer.Add(frames[0]);
  }
  EXPECT_EQ(core::ReadFile(dir + "/old.mp4"), "old bytes");
  EXPECT_EQ(std::distance(fs::directory_iterator(dir), fs::directory_iterator()), 1)
      << "temp files were left in " << dir;
}

core::Image Solid(int h, int w, uint8_t r, uint8_t g, uint8_t b) {
  core::Image img(h, w, 3);
  for (size_t i = 0; i < img.pixels.size(); i += 3)
    img.pixels[i] = r, img.pixels[i + 1] = g, img.pixels[i + 2] = b;
  return img;
}

core::Observation TwoCameras(int w, int h) {
  core::Observation obs;
  obs.cameras = {{"base", Solid(h, w, 200, 30, 30)}, {"wrist", Solid(h, w, 30, 30, 200)}};
  obs.step = 12;
  obs.phase = "act";
  return obs;
}

TEST(VideoFrameTest, CamerasSideBySideUnderTheStrip) {
  const core::Observation obs = TwoCameras(64, 48);
  const core::Image frame = VideoFrame(obs, 12, "act", core::Action{}, "noise");
  EXPECT_EQ(frame.width, 128);
  EXPECT_EQ(frame.height, 48 + kVideoStripHeight);
  EXPECT_EQ(frame.width % 2, 0);
  EXPECT_EQ(frame.height % 2, 0);
  for (int y : {kVideoStripHeight, kVideoStripHeight + 47}) {
    for (int x : {0, 63}) EXPECT_EQ(frame.at(y, x)[0], 200) << y << " " << x;
    for (int x : {64, 127}) EXPECT_EQ(frame.at(y, x)[2], 200) << y << " " << x;
  }
  // the strip shows the phase (colour bar), the step and the note
  EXPECT_NE(VideoFrame(obs, 12, "cue", core::Action{}, "noise").pixels, frame.pixels);
  EXPECT_NE(VideoFrame(obs, 13, "act", core::Action{}, "noise").pixels, frame.pixels);
  EXPECT_NE(VideoFrame(obs, 12, "act", core::Action{}, "").pixels, frame.pixels);
  // odd sizes round up to even
  core::Observation odd;
  odd.cameras = {{"base", Solid(21, 33, 10, 20, 30)}};
  const core::Image f2 = VideoFrame(odd, 0, "cue", core::Action{}, "");
  EXPECT_EQ(f2.width, 34);
  EXPECT_EQ(f2.height, 22 + kVideoStripHeight);
  EXPECT_THROW(VideoFrame(core::Observation{}, 0, "cue", core::Action{}, ""), core::Error);
}

TEST(VideoFrameTest, ActionBarsPointBySign) {
  const core::Observation obs = TwoCameras(64, 48);
  const core::Action zero{};
  const core::Action action{1, -1, 0.5f, -0.5f, 5, -5, std::nanf("")};
  const core::Image base = VideoFrame(obs, 3, "act", zero, "");
  const core::Image frame = VideoFrame(obs, 3, "act", action, "");
  const int width = frame.width, col = width / core::kActionDim;
  // the strip's bottom rows hold the bars: find the pixels the action changed, per column
  for (int i = 0; i < core::kActionDim; ++i) {
    const double centre = i * col + col / 2;
    int left = 0, right = 0, max_right = 0;
    for (int y = 0; y < kVideoStripHeight; ++y) {
      for (int x = i * col; x < (i + 1) * col; ++x) {
        if (std::equal(base.at(y, x), base.at(y, x) + 3, frame.at(y, x))) continue;
        EXPECT_GE(y, kVideoStripHeight / 2) << "component " << i << " changed the top row";
        if (x < centre) ++left;
        if (x > centre) ++right, max_right = std::max(max_right, x);
      }
    }
    const float a = action[i];
    if (std::isnan(a)) {
      EXPECT_EQ(left + right, 0) << "NaN drew a bar";
    } else if (a > 0) {
      EXPECT_GT(right, 0) << "component " << i;
      EXPECT_EQ(left, 0) << "component " << i;
    } else {
      EXPECT_GT(left, 0) << "component " << i;
      EXPECT_EQ(right, 0) << "component " << i;
    }
    EXPECT_LE(max_right, (i + 1) * col) << "component " << i << " leaves its column";
  }
  // clipped to [-1, 1]: 5 draws like 1; half draws half as long
  const core::Image clipped =
      VideoFrame(obs, 3, "act", core::Action{5, -5, 0.5f, -0.5f, 1, -1, 0}, "");
  const core::Image unit = VideoFrame(obs, 3, "act", core::Action{1, -1, 0.5f, -0.5f, 1, -1, 0},
                                      "");
  EXPECT_EQ(clipped.pixels, unit.pixels);
  auto changed = [&](const core::Image& img, int i) {
    int n = 0;
    for (int y = 0; y < kVideoStripHeight; ++y)
      for (int x = i * col; x < (i + 1) * col; ++x)
        n += !std::equal(base.at(y, x), base.at(y, x) + 3, img.at(y, x));
    return n;
  };
  EXPECT_NEAR(changed(unit, 2) * 2.0, changed(unit, 0), changed(unit, 0) * 0.25);
}

}  // namespace
}  // namespace muvla::diag
