// Camera images to policy frames: encodings, fitting, refusals.

#include <gtest/gtest.h>
#include <sensor_msgs/image_encodings.h>

#include <opencv2/imgcodecs.hpp>

#include "rltsc_agent/image_input.h"
#include "rltsc_sim/png_writer.h"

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

// A PNG (what the simulator's camera/image_raw/compressed carries) is
// lossless: the same bytes as the raw image. A JPEG at quality 95 is close
// (and its colours in the right order). Both go through the same fitting.
TEST(ImageInput, CompressedPngEqualsTheRawImageAndJpegIsClose) {
  const sensor_msgs::Image raw = make_image(84, 84, enc::RGB8, 3, noise);
  rltsc_sim::Image image;
  image.width = image.height = 84;
  image.rgb = raw.data;
  sensor_msgs::CompressedImage png;
  png.format = "rgb8; png compressed rgb8";
  png.data = rltsc_sim::encode_png(image);
  EXPECT_EQ(to_policy_frame(png, 84, 84, FitMode::kCrop).rgb, raw.data);
  EXPECT_EQ(to_policy_frame(png, 42, 42, FitMode::kCrop).rgb,
            to_policy_frame(raw, 42, 42, FitMode::kCrop).rgb);

  // A smooth red-to-blue image: JPEG keeps it to a few levels.
  const sensor_msgs::Image smooth = make_image(64, 64, enc::RGB8, 3, [](int, int c, int k) {
    return static_cast<std::uint8_t>(k == 0 ? 255 - 4 * c : k == 2 ? 4 * c : 40);
  });
  cv::Mat bgr(64, 64, CV_8UC3);
  for (int r = 0; r < 64; ++r)
    for (int c = 0; c < 64; ++c)
      for (int k = 0; k < 3; ++k) bgr.at<cv::Vec3b>(r, c)[2 - k] = smooth.data[(r * 64 + c) * 3 + k];
  sensor_msgs::CompressedImage jpeg;
  jpeg.format = "rgb8; jpeg compressed bgr8";
  cv::imencode(".jpg", bgr, jpeg.data, {cv::IMWRITE_JPEG_QUALITY, 95});
  const rltsc_sim::Image decoded = to_policy_frame(jpeg, 64, 64, FitMode::kCrop);
  double worst = 0;
  for (std::size_t i = 0; i < decoded.rgb.size(); ++i)
    worst = std::max(worst, std::abs(static_cast<double>(decoded.rgb[i]) - smooth.data[i]));
  EXPECT_LT(worst, 12) << "JPEG at quality 95 of a smooth image";
  EXPECT_GT(rgb_at(decoded, 10, 2)[0], 200);  // red on the left stays red: not swapped with blue
  EXPECT_LT(rgb_at(decoded, 10, 2)[2], 40);
}

TEST(ImageInput, CorruptOrEmptyCompressedImagesAreRefusedByName) {
  rltsc_sim::Image image;
  image.width = image.height = 16;
  image.rgb.assign(16 * 16 * 3, 100);
  sensor_msgs::CompressedImage msg;
  msg.format = "rgb8; png compressed rgb8";
  msg.data = rltsc_sim::encode_png(image);
  msg.data.resize(msg.data.size() / 2);  // cut in half, as a dropped packet leaves it
  for (std::size_t i = 8; i < msg.data.size(); ++i) msg.data[i] ^= 0x5a;
  try {
    to_policy_frame(msg, 16, 16, FitMode::kCrop);
    FAIL() << "a corrupt payload decoded";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("corrupt compressed image (format 'rgb8; png compressed rgb8'"),
              std::string::npos)
        << e.what();
  }
  msg.data.clear();
  EXPECT_THROW(to_policy_frame(msg, 16, 16, FitMode::kCrop), std::invalid_argument);
  msg.data = {'n', 'o', 't', ' ', 'a', 'n', ' ', 'i', 'm', 'a', 'g', 'e'};
  EXPECT_THROW(to_policy_frame(msg, 16, 16, FitMode::kCrop), std::invalid_argument);
}

}  // namespace
}  // namespace rltsc_agent
