// Camera images to policy frames: encodings, fitting, refusals.

#include <gtest/gtest.h>
#include <sensor_msgs/image_encodings.h>

#include "rltsc_agent/image_input.h"

namespace rltsc_agent {
namespace {

namespace enc = sensor_msgs::image_encodings;

// An image whose pixel (r, c) has channels pixel(r, c, k).
template <typename Pixel>
sensor_msgs::Image make_image(int width, int height, const std::string& encoding, int channels, Pixel pixel) {
  sensor_msgs::Image msg;
  msg.width = width;
  msg.height = height;
  msg.encoding = encoding;
  msg.step = width * channels;
  msg.data.resize(static_cast<std::size_t>(msg.step) * height);
  for (int r = 0; r < height; ++r)
    for (int c = 0; c < width; ++c)
      for (int k = 0; k < channels; ++k) msg.data[(r * width + c) * channels + k] = pixel(r, c, k);
  return msg;
}

std::array<int, 3> rgb_at(const rltsc_sim::Image& frame, int r, int c) {
  const std::size_t i = (static_cast<std::size_t>(r) * frame.width + c) * 3;
  return {frame.rgb[i], frame.rgb[i + 1], frame.rgb[i + 2]};
}

auto noise = [](int r, int c, int k) { return static_cast<std::uint8_t>((r * 31 + c * 17 + k * 101) % 256); };

TEST(ImageInput, Rgb8OfTheInputSizeIsCopiedByteForByte) {
  const sensor_msgs::Image msg = make_image(84, 84, enc::RGB8, 3, noise);
  const rltsc_sim::Image frame = to_policy_frame(msg, 84, 84, FitMode::kCrop);
  EXPECT_EQ(frame.width, 84);
  EXPECT_EQ(frame.height, 84);
  EXPECT_EQ(frame.rgb, msg.data);
}

TEST(ImageInput, CameraEncodingsBecomeRgb) {
  const rltsc_sim::Image reference =
      to_policy_frame(make_image(84, 84, enc::RGB8, 3, noise), 84, 84, FitMode::kCrop);
  auto swapped = [](int r, int c, int k) { return noise(r, c, 2 - k); };
  EXPECT_EQ(to_policy_frame(make_image(84, 84, enc::BGR8, 3, swapped), 84, 84, FitMode::kCrop).rgb,
            reference.rgb);
  auto rgba = [](int r, int c, int k) { return k == 3 ? std::uint8_t(7) : noise(r, c, k); };
  EXPECT_EQ(to_policy_frame(make_image(84, 84, enc::RGBA8, 4, rgba), 84, 84, FitMode::kCrop).rgb,
            reference.rgb);
  auto bgra = [](int r, int c, int k) { return k == 3 ? std::uint8_t(200) : noise(r, c, 2 - k); };
  EXPECT_EQ(to_policy_frame(make_image(84, 84, enc::BGRA8, 4, bgra), 84, 84, FitMode::kCrop).rgb,
            reference.rgb);
  auto gray = [](int r, int c, int) { return static_cast<std::uint8_t>((r + 2 * c) % 256); };
  const rltsc_sim::Image mono =
      to_policy_frame(make_image(84, 84, enc::MONO8, 1, gray), 84, 84, FitMode::kCrop);
  for (int r : {0, 40, 83})
    for (int c : {0, 13, 83}) {
      const int v = (r + 2 * c) % 256;
      EXPECT_EQ(rgb_at(mono, r, c), (std::array<int, 3>{v, v, v}));
    }
}

TEST(ImageInput, CropKeepsTheCentreStretchKeepsEverything) {
  // 168x84: red in the outer quarters, blue in the middle half.
  auto bands = [](int, int c, int k) {
    const bool middle = c >= 42 && c < 126;
    return static_cast<std::uint8_t>((middle ? k == 2 : k == 0) ? 255 : 0);
  };
  const sensor_msgs::Image wide = make_image(168, 84, enc::RGB8, 3, bands);
  const rltsc_sim::Image cropped = to_policy_frame(wide, 84, 84, FitMode::kCrop);
  for (int r : {0, 83})
    for (int c : {0, 42, 83})
      EXPECT_EQ(rgb_at(cropped, r, c), (std::array<int, 3>{0, 0, 255})) << r << "," << c;
  const rltsc_sim::Image stretched = to_policy_frame(wide, 84, 84, FitMode::kStretch);
  EXPECT_EQ(rgb_at(stretched, 10, 0), (std::array<int, 3>{255, 0, 0}));
  EXPECT_EQ(rgb_at(stretched, 10, 42), (std::array<int, 3>{0, 0, 255}));
  EXPECT_EQ(rgb_at(stretched, 10, 83), (std::array<int, 3>{255, 0, 0}));
}

TEST(ImageInput, ShrinkingAveragesAreasAndOddSizesWork) {
  // 2x2 blocks of one value each: halving gives the blocks' values exactly.
  auto blocks = [](int r, int c, int k) {
    return static_cast<std::uint8_t>(((r / 2) * 7 + (c / 2) * 3 + k) % 256);
  };
  const rltsc_sim::Image half =
      to_policy_frame(make_image(168, 168, enc::RGB8, 3, blocks), 84, 84, FitMode::kCrop);
  for (int r : {0, 17, 83})
    for (int c : {0, 50, 83})
      EXPECT_EQ(rgb_at(half, r, c), (std::array<int, 3>{(r * 7 + c * 3) % 256, (r * 7 + c * 3 + 1) % 256,
                                                        (r * 7 + c * 3 + 2) % 256}));
  const rltsc_sim::Image odd =
      to_policy_frame(make_image(101, 77, enc::BGR8, 3, noise), 84, 84, FitMode::kCrop);
  EXPECT_EQ(odd.width, 84);
  EXPECT_EQ(odd.rgb.size(), 84u * 84u * 3u);
  const rltsc_sim::Image small =
      to_policy_frame(make_image(40, 30, enc::MONO8, 1, noise), 84, 84, FitMode::kStretch);
  EXPECT_EQ(small.rgb.size(), 84u * 84u * 3u);
}

void expect_refused(const sensor_msgs::Image& msg, const std::string& naming) {
  try {
    to_policy_frame(msg, 84, 84, FitMode::kCrop);
    FAIL() << "accepted: " << naming;
  } catch (const std::invalid_argument& error) {
    EXPECT_NE(std::string(error.what()).find(naming), std::string::npos) << error.what();
  }
}

TEST(ImageInput, EmptyUnknownAndShortImagesAreRefusedByName) {
  expect_refused(sensor_msgs::Image(), "empty");
  expect_refused(make_image(8, 8, "weird_format", 3, noise), "weird_format");
  sensor_msgs::Image short_data = make_image(84, 84, enc::RGB8, 3, noise);
  short_data.data.resize(100);
  expect_refused(short_data, "carries only 100 bytes");
  EXPECT_EQ(parse_fit_mode("stretch"), FitMode::kStretch);
  EXPECT_THROW(parse_fit_mode("zoom"), std::invalid_argument);
}

}  // namespace
}  // namespace rltsc_agent
