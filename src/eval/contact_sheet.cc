#include "eval/contact_sheet.h"

#include <algorithm>
#include <cctype>
#include <cstring>
#include <string>

#include "core/error.h"

namespace muvla::eval {

namespace {

// 3×5 glyphs, one row per 3-bit value (bit 2 = left column).
struct Glyph {
  char c;
  uint8_t rows[5];
};
constexpr Glyph kGlyphs[] = {
    {'0', {7, 5, 5, 5, 7}}, {'1', {2, 6, 2, 2, 7}}, {'2', {7, 1, 7, 4, 7}},
    {'3', {7, 1, 7, 1, 7}}, {'4', {5, 5, 7, 1, 1}}, {'5', {7, 4, 7, 1, 7}},
    {'6', {7, 4, 7, 5, 7}}, {'7', {7, 1, 1, 2, 2}}, {'8', {7, 5, 7, 5, 7}},
    {'9', {7, 5, 7, 1, 7}}, {'A', {2, 5, 7, 5, 5}}, {'C', {7, 4, 4, 4, 7}},
    {'E', {7, 4, 6, 4, 7}}, {'M', {5, 7, 7, 5, 5}}, {'P', {6, 5, 6, 4, 4}},
    {'T', {7, 2, 2, 2, 2}}, {'U', {5, 5, 5, 5, 7}}, {'Y', {5, 5, 2, 2, 2}},
    {'S', {7, 4, 7, 1, 7}}, {' ', {0, 0, 0, 0, 0}}, {'=', {0, 7, 0, 7, 0}},
    {':', {0, 2, 0, 2, 0}},
    // the rest of A-Z, then punctuation
    {'B', {6, 5, 6, 5, 6}}, {'D', {6, 5, 5, 5, 6}}, {'F', {7, 4, 6, 4, 4}},
    {'G', {7, 4, 5, 5, 7}}, {'H', {5, 5, 7, 5, 5}}, {'I', {7, 2, 2, 2, 7}},
    {'J', {1, 1, 1, 5, 7}}, {'K', {5, 5, 6, 5, 5}}, {'L', {4, 4, 4, 4, 7}},
    {'N', {6, 5, 5, 5, 5}}, {'O', {2, 5, 5, 5, 2}}, {'Q', {2, 5, 5, 6, 3}},
    {'R', {6, 5, 6, 5, 5}}, {'V', {5, 5, 5, 5, 2}}, {'W', {5, 5, 7, 7, 5}},
    {'X', {5, 5, 2, 5, 5}}, {'Z', {7, 1, 2, 4, 7}}, {'.', {0, 0, 0, 0, 2}},
    {',', {0, 0, 0, 2, 4}}, {'-', {0, 0, 7, 0, 0}}, {'+', {0, 2, 7, 2, 0}},
    {'/', {1, 1, 2, 4, 4}}, {'(', {1, 2, 2, 2, 1}}, {')', {4, 2, 2, 2, 4}},
    {'%', {5, 1, 2, 4, 5}}, {'_', {0, 0, 0, 0, 7}}, {'#', {5, 7, 5, 7, 5}},
};
constexpr uint8_t kUnknown[5] = {7, 5, 5, 5, 7};
constexpr int kLabelHeight = 14;
constexpr int kGap = 2;

const uint8_t* GlyphRows(char c) {
  const char u = char(std::toupper(static_cast<unsigned char>(c)));
  for (const Glyph& g : kGlyphs) {
    if (g.c == u) return g.rows;
  }
  return kUnknown;
}

void FillRect(core::Image* img, int x0, int y0, int w, int h, const uint8_t rgb[3]) {
  for (int y = std::max(0, y0); y < std::min(img->height, y0 + h); ++y) {
    for (int x = std::max(0, x0); x < std::min(img->width, x0 + w); ++x) {
      std::memcpy(img->at(y, x), rgb, 3);
    }
  }
}

void PhaseColour(const std::string& phase, uint8_t rgb[3]) {
  const uint8_t* c;
  static const uint8_t kCue[3] = {230, 200, 40}, kEmpty[3] = {150, 150, 150},
                       kAct[3] = {60, 180, 75}, kOther[3] = {70, 110, 200};
  if (phase == "cue") c = kCue;
  else if (phase == "empty") c = kEmpty;
  else if (phase == "act") c = kAct;
  else c = kOther;
  std::memcpy(rgb, c, 3);
}

}  // namespace

void DrawText(core::Image* image, int x, int y, const std::string& text, int scale,
              const uint8_t rgb[3]) {
  for (size_t i = 0; i < text.size(); ++i) {
    const uint8_t* rows = GlyphRows(text[i]);
    const int gx = x + int(i) * 4 * scale;
    for (int r = 0; r < 5; ++r) {
      for (int c = 0; c < 3; ++c) {
        if (rows[r] & (4 >> c)) FillRect(image, gx + c * scale, y + r * scale, scale, scale, rgb);
      }
    }
  }
}

core::Image BuildContactSheet(const std::vector<core::Observation>& frames,
                              const ContactSheetOptions& options) {
  MUVLA_CHECK(!frames.empty(), "BuildContactSheet: no frames");
  MUVLA_CHECK(options.columns >= 1 && options.downscale >= 1,
              "BuildContactSheet: columns and downscale must be >= 1");
  const core::Observation& first = frames.front();
  MUVLA_CHECK(!first.cameras.empty(), "BuildContactSheet: observations carry no images");
  const int ds = options.downscale;
  const int cam_h = first.cameras[0].second.height / ds;
  const int cam_w = first.cameras[0].second.width / ds;
  const int ncam = int(first.cameras.size());
  const int tile_w = ncam * cam_w + (ncam - 1) * kGap;
  const int tile_h = kLabelHeight + cam_h;
  const int cols = std::min(options.columns, int(frames.size()));
  const int rows = (int(frames.size()) + cols - 1) / cols;
  core::Image sheet(rows * (tile_h + kGap) + kGap, cols * (tile_w + kGap) + kGap, 3);
  const uint8_t kBackground[3] = {24, 24, 28}, kText[3] = {240, 240, 240};
  FillRect(&sheet, 0, 0, sheet.width, sheet.height, kBackground);

  for (size_t f = 0; f < frames.size(); ++f) {
    const core::Observation& obs = frames[f];
    MUVLA_CHECK(int(obs.cameras.size()) == ncam, "BuildContactSheet: frame {} has {} cameras, "
                "frame 0 has {}", f, obs.cameras.size(), ncam);
    const int x0 = kGap + int(f % cols) * (tile_w + kGap);
    const int y0 = kGap + int(f / cols) * (tile_h + kGap);
    uint8_t bar[3];
    PhaseColour(obs.phase, bar);
    FillRect(&sheet, x0, y0, 6, kLabelHeight - 2, bar);
    std::string phase = obs.phase;
    for (char& c : phase) c = char(std::toupper(static_cast<unsigned char>(c)));
    DrawText(&sheet, x0 + 10, y0 + 1, "T" + std::to_string(obs.step) + " " + phase, 2, kText);
    for (int c = 0; c < ncam; ++c) {
      const core::Image& img = obs.cameras[c].second;
      MUVLA_CHECK(img.height / ds == cam_h && img.width / ds == cam_w && img.channels == 3,
                  "BuildContactSheet: frame {} camera {} has another size", f, c);
      const int cx = x0 + c * (cam_w + kGap);
      const int cy = y0 + kLabelHeight;
      for (int y = 0; y < cam_h; ++y) {
        for (int x = 0; x < cam_w; ++x) {
          int sum[3] = {0, 0, 0};
          for (int dy = 0; dy < ds; ++dy)
            for (int dx = 0; dx < ds; ++dx)
              for (int k = 0; k < 3; ++k) sum[k] += img.at(y * ds + dy, x * ds + dx)[k];
          uint8_t* out = sheet.at(cy + y, cx + x);
          for (int k = 0; k < 3; ++k) out[k] = uint8_t(sum[k] / (ds * ds));
        }
      }
    }
  }
  return sheet;
}

}  // namespace muvla::eval
