#pragma once

// Camera images as a deployed policy's input frames: the encodings cameras
// publish, converted to rgb8 with cv_bridge, and fitted to the size the
// policy was trained on. No node handle needed (unit-tested without a master).

#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>

#include <string>

#include "rltsc_sim/image.h"

namespace rltsc_agent {

/// How an image of another size becomes the input size.
enum class FitMode {
  kCrop,     ///< centre crop to the input's aspect ratio, then resize (no distortion)
  kStretch,  ///< resize the whole image (aspect ratio not kept)
};
FitMode parse_fit_mode(const std::string& name);  ///< "crop" | "stretch"

/// The image as an rgb8 frame of width x height. rgb8, bgr8, rgba8, bgra8,
/// mono8 (and whatever else cv_bridge turns into rgb8) are accepted; an
/// image already rgb8 of that size is copied byte for byte, others are
/// resampled with area averaging (shrinking) or bilinear interpolation
/// (enlarging). std::invalid_argument naming the problem for an empty
/// image, an encoding that cannot become rgb8, or data that does not match
/// the image's size and step.
rltsc_sim::Image to_policy_frame(const sensor_msgs::Image& msg, int width, int height, FitMode fit);

/// A JPEG or PNG CompressedImage (image_transport's `compressed`, what real
/// cameras' drivers publish) decoded and fitted the same way.
/// std::invalid_argument naming the format and size for an empty or
/// corrupt payload.
rltsc_sim::Image to_policy_frame(const sensor_msgs::CompressedImage& msg, int width, int height, FitMode fit);

}  // namespace rltsc_agent
