// Image buffers: row-major, top row first, interleaved channels, uint8.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace muvla::core {

// An 8-bit image, H×W×C, top row first (never the bottom-up OpenGL read-back order).
struct Image {
  int height = 0;
  int width = 0;
  int channels = 3;
  std::vector<uint8_t> pixels;  // size height*width*channels

  Image() = default;
  Image(int h, int w, int c = 3) : height(h), width(w), channels(c), pixels(size_t(h) * w * c, 0) {}
  size_t size() const { return pixels.size(); }
  uint8_t* at(int y, int x) { return &pixels[(size_t(y) * width + x) * channels]; }
  const uint8_t* at(int y, int x) const { return &pixels[(size_t(y) * width + x) * channels]; }
  bool operator==(const Image& o) const {
    return height == o.height && width == o.width && channels == o.channels && pixels == o.pixels;
  }
};

// Writes an RGB or RGBA image as PNG (atomically). Throws Error on failure.
void WritePng(const std::string& path, const Image& image);
// Reads a PNG as 8-bit RGB. Throws Error naming the file on failure.
Image ReadPng(const std::string& path);

}  // namespace muvla::core
