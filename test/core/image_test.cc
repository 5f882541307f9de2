// Tests for core/image: PNG round trip through libpng, RGBA read back as RGB, bad input.
#include "core/image.h"

#include <unistd.h>

#include <filesystem>

#include <gtest/gtest.h>

#include "core/error.h"
#include "core/files.h"
#include "../common/temp_dir.h"

namespace muvla::core {
namespace {

std::string TempPath(const std::string& name) {
  static const std::string dir = muvla::testing::ScratchDir("image");
  return dir + "/" + name;
}

TEST(PngTest, RgbRoundTripIsExact) {
  Image img(5, 7, 3);
  for (size_t i = 0; i < img.pixels.size(); ++i) img.pixels[i] = uint8_t(i * 37 + 11);
  std::string path = TempPath("rgb.png");
  WritePng(path, img);
  Image back = ReadPng(path);
  EXPECT_EQ(back.height, 5);
  EXPECT_EQ(back.width, 7);
  EXPECT_TRUE(back == img);
  EXPECT_FALSE(FileExists(path + ".tmp." + std::to_string(getpid())));
}

TEST(PngTest, RgbaOpaqueReadsAsRgb) {
  Image img(3, 4, 4);
  for (int y = 0; y < 3; ++y) {
    for (int x = 0; x < 4; ++x) {
      uint8_t* p = img.at(y, x);
      p[0] = uint8_t(10 * y);
      p[1] = uint8_t(20 * x);
      p[2] = 200;
      p[3] = 255;
    }
  }
  std::string path = TempPath("rgba.png");
  WritePng(path, img);
  Image back = ReadPng(path);
  ASSERT_EQ(back.channels, 3);
  EXPECT_EQ(back.at(2, 3)[0], 20);
  EXPECT_EQ(back.at(2, 3)[1], 60);
  EXPECT_EQ(back.at(2, 3)[2], 200);
}

TEST(PngTest, NotAPngNamesFile) {
  std::string path = TempPath("bad.png");
  WriteFileAtomic(path, std::string("definitely not a png"));
  try {
    ReadPng(path);
    FAIL() << "expected Error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  }
  Image two_channels(2, 2, 2);
  EXPECT_THROW(WritePng(TempPath("two.png"), two_channels), Error);
}

}  // namespace
}  // namespace muvla::core
