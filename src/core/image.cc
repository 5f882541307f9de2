// PNG I/O through libpng's simplified API (png_image_*). Writes go through WriteFileAtomic.
#include "core/image.h"

#include <png.h>

#include <cstring>

#include "core/error.h"
#include "core/files.h"

namespace muvla::core {

void WritePng(const std::string& path, const Image& image) {
  MUVLA_CHECK(image.channels == 3 || image.channels == 4,
              "WritePng '{}': expected 3 (RGB) or 4 (RGBA) channels, got {}", path, image.channels);
  MUVLA_CHECK(image.height > 0 && image.width > 0, "WritePng '{}': empty image {}x{}", path,
              image.height, image.width);
  MUVLA_CHECK(image.pixels.size() == size_t(image.height) * image.width * image.channels,
              "WritePng '{}': {} pixel bytes for {}x{}x{}", path, image.pixels.size(), image.height,
              image.width, image.channels);
  png_image png;
  std::memset(&png, 0, sizeof(png));
  png.version = PNG_IMAGE_VERSION;
  png.width = png_uint_32(image.width);
  png.height = png_uint_32(image.height);
  png.format = image.channels == 4 ? PNG_FORMAT_RGBA : PNG_FORMAT_RGB;

  // first call sizes the buffer, second call fills it
  png_alloc_size_t size = 0;
  int ok = png_image_write_to_memory(&png, nullptr, &size, 0, image.pixels.data(), 0, nullptr);
  MUVLA_CHECK(ok != 0, "WritePng '{}': libpng: {}", path, png.message);
  std::string bytes(size, '\0');
  ok = png_image_write_to_memory(&png, bytes.data(), &size, 0, image.pixels.data(), 0, nullptr);
  MUVLA_CHECK(ok != 0, "WritePng '{}': libpng: {}", path, png.message);
  bytes.resize(size);
  WriteFileAtomic(path, bytes);
}

Image ReadPng(const std::string& path) {
  std::string bytes = ReadFile(path);
  png_image png;
  std::memset(&png, 0, sizeof(png));
  png.version = PNG_IMAGE_VERSION;
  int ok = png_image_begin_read_from_memory(&png, bytes.data(), bytes.size());
  MUVLA_CHECK(ok != 0, "ReadPng '{}': not a readable PNG: {}", path, png.message);
  png.format = PNG_FORMAT_RGB;
  Image image(int(png.height), int(png.width), 3);
  ok = png_image_finish_read(&png, nullptr, image.pixels.data(), 0, nullptr);
  if (ok == 0) {
    std::string message = png.message;
    png_image_free(&png);
    MUVLA_FAIL("ReadPng '{}': libpng: {}", path, message);
  }
  return image;
}

}  // namespace muvla::core
