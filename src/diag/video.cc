// Mp4Writer (libavformat's mp4 muxer + libavcodec's libx264, MPEG-4 part 2 as the fallback)
// and the VideoFrame layout. See video.h for the contract.
#include "diag/video.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstring>

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/dict.h>
#include <libavutil/error.h>
#include <libavutil/frame.h>
#include <libavutil/opt.h>
#include <libswscale/swscale.h>
}

#include "core/error.h"
#include "eval/contact_sheet.h"

namespace muvla::diag {

namespace {

std::string AvError(int err) {
  char buf[AV_ERROR_MAX_STRING_SIZE] = {0};
  av_strerror(err, buf, sizeof buf);
  return buf;
}

// Encoders in order of preference, with their settings. Debian's Chromium 156 plays H.264, VP9
// and AV1 in mp4, but not MPEG-4 part 2 ("no supported streams"): that one is the last resort
// for players other than browsers.
struct EncoderChoice {
  const char* name;
  const char* options;  // "key=value:key=value" for av_dict_parse_string
};
constexpr EncoderChoice kEncoders[] = {
    {"libx264", "preset=medium:crf=18:profile=high"},
    {"libvpx-vp9", "crf=24:b=0:deadline=good:cpu-used=4"},
    {"libaom-av1", "crf=24:b=0:cpu-used=6"},
    {"mpeg4", ""},
};

}  // namespace

struct Mp4Writer::Impl {
  std::string path, tmp, codec;
  int width = 0, height = 0, enc_w = 0, enc_h = 0;
  int64_t next_pts = 0;
  bool closed = false, failed = false;
  AVFormatContext* fmt = nullptr;
  AVCodecContext* enc = nullptr;
  AVStream* stream = nullptr;
  AVFrame* frame = nullptr;
  AVPacket* packet = nullptr;
  SwsContext* sws = nullptr;
  std::vector<uint8_t> padded;  // RGB of the encoded size (odd sizes only)

  [[noreturn]] void Fail(const std::string& what, int err) {
    failed = true;
    MUVLA_FAIL("mp4 '{}': {}{}{}", path, what, err != 0 ? ": " : "",
               err != 0 ? AvError(err) : std::string());
  }

  // Sends `f` (nullptr = flush) and writes every packet the encoder has ready.
  void Encode(const AVFrame* f) {
    int err = avcodec_send_frame(enc, f);
    if (err < 0) Fail("encoding a frame failed", err);
    for (;;) {
      err = avcodec_receive_packet(enc, packet);
      if (err == AVERROR(EAGAIN) || err == AVERROR_EOF) return;
      if (err < 0) Fail("encoding a frame failed", err);
      av_packet_rescale_ts(packet, enc->time_base, stream->time_base);
      packet->stream_index = stream->index;
      err = av_interleaved_write_frame(fmt, packet);  // takes the packet's reference
      if (err < 0) Fail(fmt::format("writing '{}' failed", tmp), err);
    }
  }

  void Release() {
    sws_freeContext(sws);
    sws = nullptr;
    av_packet_free(&packet);
    av_frame_free(&frame);
    avcodec_free_context(&enc);
    if (fmt != nullptr) {
      if (fmt->pb != nullptr) avio_closep(&fmt->pb);
      avformat_free_context(fmt);
      fmt = nullptr;
    }
  }

  ~Impl() {
    Release();
    if (!closed && !tmp.empty()) std::remove(tmp.c_str());
  }
};

Mp4Writer::Mp4Writer(const std::string& path, int width, int height, int fps)
    : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.path = path;
  MUVLA_CHECK(width > 0 && height > 0 && fps > 0,
              "mp4 '{}': width, height and fps must be positive (got {}×{} at {} fps)", path,
              width, height, fps);
  m.width = width;
  m.height = height;
  m.enc_w = width + (width & 1);
  m.enc_h = height + (height & 1);
  static std::atomic<int> counter{0};
  const std::string tmp = fmt::format("{}.tmp.{}.{}", path, ::getpid(), counter++);

  const AVCodec* codec = nullptr;
  const char* options = "";
  for (const EncoderChoice& e : kEncoders) {
    if ((codec = avcodec_find_encoder_by_name(e.name)) != nullptr) {
      options = e.options;
      break;
    }
  }
  if (codec == nullptr)
    m.Fail("this libavcodec has none of the encoders libx264, libvpx-vp9, libaom-av1, mpeg4", 0);
  // libav's per-stream chatter (x264's statistics, the muxer's second pass) is noise on the
  // console; errors still show. A level the program chose itself is left alone.
  if (av_log_get_level() == AV_LOG_INFO) av_log_set_level(AV_LOG_ERROR);
  m.codec = codec->name;

  int err = avformat_alloc_output_context2(&m.fmt, nullptr, "mp4", tmp.c_str());
  if (err < 0) m.Fail("cannot set up the mp4 muxer", err);
  m.enc = avcodec_alloc_context3(codec);
  m.frame = av_frame_alloc();
  m.packet = av_packet_alloc();
  m.stream = avformat_new_stream(m.fmt, nullptr);
  if (m.enc == nullptr || m.frame == nullptr || m.packet == nullptr || m.stream == nullptr)
    m.Fail("out of memory", AVERROR(ENOMEM));

  AVCodecContext* enc = m.enc;
  enc->width = m.enc_w;
  enc->height = m.enc_h;
  enc->pix_fmt = AV_PIX_FMT_YUV420P;
  enc->time_base = AVRational{1, fps};
  enc->framerate = AVRational{fps, 1};
  enc->gop_size = 2 * fps;  // a keyframe every 2 s: the report's videos seek quickly
  enc->thread_count = 1;    // deterministic bytes (x264's frame threads depend on the count)
  enc->color_primaries = AVCOL_PRI_BT709;
  enc->color_trc = AVCOL_TRC_IEC61966_2_1;  // the frames are sRGB
  enc->colorspace = AVCOL_SPC_BT709;
  enc->color_range = AVCOL_RANGE_MPEG;
  if (std::strcmp(codec->name, "mpeg4") == 0) {
    enc->flags |= AV_CODEC_FLAG_QSCALE;
    enc->global_quality = FF_QP2LAMBDA * 3;
  }
  if (m.fmt->oformat->flags & AVFMT_GLOBALHEADER) enc->flags |= AV_CODEC_FLAG_GLOBAL_HEADER;
  AVDictionary* codec_opts = nullptr;
  av_dict_parse_string(&codec_opts, options, "=", ":", 0);
  err = avcodec_open2(enc, codec, &codec_opts);
  av_dict_free(&codec_opts);
  if (err < 0) m.Fail(fmt::format("cannot open the {} encoder", codec->name), err);
  err = avcodec_parameters_from_context(m.stream->codecpar, enc);
  if (err < 0) m.Fail("cannot copy the encoder parameters", err);
  m.stream->time_base = enc->time_base;
  m.stream->avg_frame_rate = enc->framerate;

  err = avio_open(&m.fmt->pb, tmp.c_str(), AVIO_FLAG_WRITE);
  if (err < 0) m.Fail(fmt::format("cannot create '{}'", tmp), err);
  m.tmp = tmp;  // from here on the destructor removes it
  AVDictionary* mux_opts = nullptr;
  av_dict_set(&mux_opts, "movflags", "+faststart", 0);
  err = avformat_write_header(m.fmt, &mux_opts);
  av_dict_free(&mux_opts);
  if (err < 0) m.Fail(fmt::format("cannot write the mp4 header to '{}'", tmp), err);

  m.frame->format = enc->pix_fmt;
  m.frame->width = m.enc_w;
  m.frame->height = m.enc_h;
  m.frame->color_primaries = enc->color_primaries;
  m.frame->color_trc = enc->color_trc;
  m.frame->colorspace = enc->colorspace;
  m.frame->color_range = enc->color_range;
  err = av_frame_get_buffer(m.frame, 0);
  if (err < 0) m.Fail("cannot allocate a frame", err);
  m.sws = sws_getContext(m.enc_w, m.enc_h, AV_PIX_FMT_RGB24, m.enc_w, m.enc_h,
                         AV_PIX_FMT_YUV420P, SWS_BICUBIC | SWS_ACCURATE_RND | SWS_FULL_CHR_H_INP,
                         nullptr, nullptr, nullptr);
  if (m.sws == nullptr) m.Fail("cannot set up the RGB → YUV conversion", 0);
  const int* bt709 = sws_getCoefficients(SWS_CS_ITU709);
  sws_setColorspaceDetails(m.sws, bt709, /*srcRange=*/1, bt709, /*dstRange=*/0, 0, 1 << 16,
                           1 << 16);
  if (m.enc_w != width || m.enc_h != height) m.padded.resize(size_t(m.enc_w) * m.enc_h * 3);
}

Mp4Writer::~Mp4Writer() = default;
Mp4Writer::Mp4Writer(Mp4Writer&&) noexcept = default;
Mp4Writer& Mp4Writer::operator=(Mp4Writer&&) noexcept = default;

void Mp4Writer::Add(const core::Image& rgb) {
  MUVLA_CHECK(impl_ != nullptr, "Mp4Writer: used after a move");
  Impl& m = *impl_;
  MUVLA_CHECK(!m.closed, "mp4 '{}': Add after Close", m.path);
  MUVLA_CHECK(!m.failed, "mp4 '{}': Add after an earlier error", m.path);
  MUVLA_CHECK(rgb.width == m.width && rgb.height == m.height && rgb.channels == 3 &&
                  rgb.pixels.size() == size_t(rgb.width) * rgb.height * 3,
              "mp4 '{}': frame {} is {}×{}×{}, the video is {}×{}×3", m.path, m.next_pts,
              rgb.width, rgb.height, rgb.channels, m.width, m.height);
  const uint8_t* src = rgb.pixels.data();
  if (!m.padded.empty()) {  // odd size: repeat the last column / row
    const size_t row = size_t(m.width) * 3, padded_row = size_t(m.enc_w) * 3;
    for (int y = 0; y < m.enc_h; ++y) {
      uint8_t* out = &m.padded[y * padded_row];
      std::memcpy(out, src + std::min(y, m.height - 1) * row, row);
      if (m.enc_w != m.width) std::memcpy(out + row, out + row - 3, 3);
    }
    src = m.padded.data();
  }
  int err = av_frame_make_writable(m.frame);
  if (err < 0) m.Fail("cannot reuse the frame buffer", err);
  const uint8_t* planes[1] = {src};
  const int strides[1] = {m.enc_w * 3};
  sws_scale(m.sws, planes, strides, 0, m.enc_h, m.frame->data, m.frame->linesize);
  m.frame->pts = m.next_pts++;
  m.Encode(m.frame);
}

void Mp4Writer::Close() {
  MUVLA_CHECK(impl_ != nullptr, "Mp4Writer: used after a move");
  Impl& m = *impl_;
  MUVLA_CHECK(!m.closed, "mp4 '{}': closed twice", m.path);
  MUVLA_CHECK(!m.failed, "mp4 '{}': Close after an earlier error", m.path);
  MUVLA_CHECK(m.next_pts > 0, "mp4 '{}': no frames were added", m.path);
  m.Encode(nullptr);
  int err = av_write_trailer(m.fmt);  // with faststart: rewrites the file, moov first
  if (err < 0) m.Fail(fmt::format("cannot finish '{}'", m.tmp), err);
  err = avio_closep(&m.fmt->pb);
  if (err < 0) m.Fail(fmt::format("cannot close '{}'", m.tmp), err);
  m.Release();
  const int fd = ::open(m.tmp.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd >= 0) {
    ::fsync(fd);
    ::close(fd);
  }
  if (std::rename(m.tmp.c_str(), m.path.c_str()) != 0) {
    m.failed = true;
    MUVLA_FAIL("mp4 '{}': cannot rename '{}' onto it: {}", m.path, m.tmp, std::strerror(errno));
  }
  m.closed = true;
}

const std::string& Mp4Writer::codec() const { return impl_->codec; }
int Mp4Writer::encoded_width() const { return impl_->enc_w; }
int Mp4Writer::encoded_height() const { return impl_->enc_h; }
int Mp4Writer::frames() const { return int(impl_->next_pts); }

namespace {

void Fill(core::Image* img, int x0, int y0, int w, int h, const uint8_t rgb[3]) {
  for (int y = std::max(0, y0); y < std::min(img->height, y0 + h); ++y)
    for (int x = std::max(0, x0); x < std::min(img->width, x0 + w); ++x)
      std::memcpy(img->at(y, x), rgb, 3);
}

std::string Upper(std::string s) {
  for (char& c : s) c = char(std::toupper(static_cast<unsigned char>(c)));
  return s;
}

}  // namespace

core::Image VideoFrame(const core::Observation& obs, int step, const std::string& phase,
                       const core::Action& action, const std::string& note) {
  MUVLA_CHECK(!obs.cameras.empty(), "VideoFrame: step {}: the observation has no cameras", step);
  int cams_w = 0, cams_h = 0;
  for (const auto& [name, img] : obs.cameras) {
    MUVLA_CHECK(img.channels == 3 && img.width > 0 && img.height > 0 &&
                    img.pixels.size() == size_t(img.width) * img.height * 3,
                "VideoFrame: step {}: camera '{}' is not an RGB image", step, name);
    cams_w += img.width;
    cams_h = std::max(cams_h, img.height);
  }
  const int width = cams_w + (cams_w & 1);
  const int height = kVideoStripHeight + cams_h + (cams_h & 1);
  core::Image out(height, width, 3);
  static const uint8_t kBackground[3] = {24, 24, 28}, kText[3] = {240, 240, 240},
                       kNote[3] = {255, 150, 40}, kLabel[3] = {180, 180, 190},
                       kTrack[3] = {60, 60, 66}, kCentre[3] = {240, 240, 240},
                       kPositive[3] = {80, 200, 90}, kNegative[3] = {230, 70, 60};
  Fill(&out, 0, 0, width, height, kBackground);

  // row 1: phase colour (the contact sheets' colours), "T<step> <PHASE>", the note
  static const uint8_t kCue[3] = {230, 200, 40}, kEmpty[3] = {150, 150, 150},
                       kAct[3] = {60, 180, 75}, kOther[3] = {70, 110, 200};
  const uint8_t* bar = phase == "cue" ? kCue : phase == "empty" ? kEmpty : phase == "act" ? kAct
                                                                                         : kOther;
  Fill(&out, 0, 0, 6, 12, bar);
  const std::string label = "T" + std::to_string(step) + " " + Upper(phase);
  eval::DrawText(&out, 10, 1, label, 2, kText);
  if (!note.empty())
    eval::DrawText(&out, 10 + int(label.size() + 1) * 8, 1, Upper(note), 2, kNote);

  // rows 2-3: the action, one column per component: label, then the signed bar
  static const char* kNames[core::kActionDim] = {"dx", "dy", "dz", "rx", "ry", "rz", "g"};
  const int col_w = width / core::kActionDim;
  const int label_scale = col_w >= 20 ? 2 : 1;
  for (int i = 0; i < core::kActionDim; ++i) {
    const int x0 = i * col_w;
    eval::DrawText(&out, x0 + 2, 14, Upper(kNames[i]), label_scale, kLabel);
    const int track_y = 26, track_h = 8;
    const int cx = x0 + col_w / 2, half = std::max(1, (col_w - 4) / 2);
    Fill(&out, cx - half, track_y, 2 * half + 1, track_h, kTrack);
    const float a = action[i];
    if (!std::isnan(a)) {
      const int len = int(std::lround(std::clamp(a, -1.0f, 1.0f) * half));
      if (len > 0) Fill(&out, cx + 1, track_y, len, track_h, kPositive);
      if (len < 0) Fill(&out, cx + len, track_y, -len, track_h, kNegative);
    }
    Fill(&out, cx, track_y - 1, 1, track_h + 2, kCentre);
  }

  // the cameras, side by side under the strip
  int x0 = 0;
  for (const auto& [name, img] : obs.cameras) {
    for (int y = 0; y < img.height; ++y)
      std::memcpy(out.at(kVideoStripHeight + y, x0), img.at(y, 0), size_t(img.width) * 3);
    x0 += img.width;
  }
  return out;
}

}  // namespace muvla::diag
