#include "rltsc_agent/image_input.h"

#include <cv_bridge/cv_bridge.h>
#include <sensor_msgs/image_encodings.h>

#include <algorithm>
#include <cmath>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

namespace rltsc_agent {

FitMode parse_fit_mode(const std::string& name) {
  if (name == "crop") return FitMode::kCrop;
  if (name == "stretch") return FitMode::kStretch;
  throw std::invalid_argument("fit '" + name + "' is not crop or stretch");
}

namespace {

std::string describe(const sensor_msgs::Image& msg) {
  return std::to_string(msg.width) + "x" + std::to_string(msg.height) + " " +
         (msg.encoding.empty() ? "(no encoding)" : msg.encoding) + " image";
}

// The centred region of `image` with the aspect ratio width:height.
cv::Rect centre_crop(const cv::Mat& image, int width, int height) {
  const double target = static_cast<double>(width) / height;
  int crop_w = image.cols, crop_h = image.rows;
  if (static_cast<double>(image.cols) / image.rows > target) {
    crop_w = std::max(1, static_cast<int>(std::lround(image.rows * target)));
  } else {
    crop_h = std::max(1, static_cast<int>(std::lround(image.cols / target)));
  }
  return cv::Rect((image.cols - crop_w) / 2, (image.rows - crop_h) / 2, crop_w, crop_h);
}

// An rgb8 image of any size as the width x height input frame.
rltsc_sim::Image fitted_frame(cv::Mat image, int width, int height, FitMode fit) {
  if (fit == FitMode::kCrop) image = image(centre_crop(image, width, height));
  cv::Mat fitted;
  if (image.cols == width && image.rows == height) {
    fitted = image;
  } else {
    const bool shrinking = image.cols >= width && image.rows >= height;
    cv::resize(image, fitted, cv::Size(width, height), 0, 0, shrinking ? cv::INTER_AREA : cv::INTER_LINEAR);
  }
  rltsc_sim::Image frame;
  frame.width = width;
  frame.height = height;
  frame.rgb.resize(static_cast<std::size_t>(width) * height * 3);
  for (int r = 0; r < height; ++r) {
    const std::uint8_t* row = fitted.ptr<std::uint8_t>(r);
    std::copy(row, row + width * 3, frame.rgb.begin() + static_cast<std::size_t>(r) * width * 3);
  }
  return frame;
}

}  // namespace

rltsc_sim::Image to_policy_frame(const sensor_msgs::Image& msg, int width, int height, FitMode fit) {
  if (msg.width == 0 || msg.height == 0 || msg.data.empty())
    throw std::invalid_argument("empty image (" + describe(msg) + ", " + std::to_string(msg.data.size()) +
                                " bytes)");
  if (msg.step < msg.width || msg.data.size() < static_cast<std::size_t>(msg.step) * msg.height) {
    throw std::invalid_argument(describe(msg) + " with step " + std::to_string(msg.step) + " carries only " +
                                std::to_string(msg.data.size()) + " bytes");
  }
  cv_bridge::CvImageConstPtr rgb;
  try {
    rgb = cv_bridge::toCvCopy(msg, sensor_msgs::image_encodings::RGB8);
  } catch (const cv_bridge::Exception& error) {
    throw std::invalid_argument("cannot use a " + describe(msg) + ": " + error.what());
  } catch (const cv::Exception& error) {
    throw std::invalid_argument("cannot use a " + describe(msg) + ": " + error.what());
  }
  return fitted_frame(rgb->image, width, height, fit);
}

rltsc_sim::Image to_policy_frame(const sensor_msgs::CompressedImage& msg, int width, int height,
                                 FitMode fit) {
  const std::string what =
      "compressed image (format '" + msg.format + "', " + std::to_string(msg.data.size()) + " bytes)";
  if (msg.data.empty()) throw std::invalid_argument("empty " + what);
  cv::Mat bgr;
  try {
    // JPEG or PNG, told apart by the payload itself, as cv::imdecode does.
    bgr = cv::imdecode(
        cv::Mat(1, static_cast<int>(msg.data.size()), CV_8UC1, const_cast<std::uint8_t*>(msg.data.data())),
        cv::IMREAD_COLOR);
  } catch (const cv::Exception& error) {
    throw std::invalid_argument("corrupt " + what + ": " + error.what());
  }
  if (bgr.empty()) throw std::invalid_argument("corrupt " + what + ": it does not decode as JPEG or PNG");
  cv::Mat rgb;
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  return fitted_frame(rgb, width, height, fit);
}

}  // namespace rltsc_agent
