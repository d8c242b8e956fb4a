#include "rltsc_agent/augmentation.h"

#include <cmath>

namespace rltsc_agent {

namespace {

// Resamples `image` along `dim` at positions offset + 0, 1, ..., size - 1
// (in pixels; positions outside the image take the edge value, as
// replicate padding would): the 1-D half of a separable bilinear shift.
torch::Tensor shift_along(const torch::Tensor& image, int64_t dim, double offset) {
  const int64_t size = image.size(dim);
  const double start = std::floor(offset), weight = offset - start;
  const int64_t taps = weight == 0.0 ? size : size + 1;
  const torch::Tensor index =
      (torch::arange(taps, torch::TensorOptions().dtype(torch::kLong).device(image.device())) +
       static_cast<int64_t>(start))
          .clamp(0, size - 1);
  const torch::Tensor window = image.index_select(dim, index).to(torch::kFloat);
  if (weight == 0.0) return window;
  return window.narrow(dim, 0, size).lerp(window.narrow(dim, 1, size), weight);
}

}  // namespace

torch::Tensor shift_images(const torch::Tensor& images, const torch::Tensor& shifts, int pad) {
  TORCH_CHECK(images.dim() == 4, "shift_images: images must be [B, C, H, W]");
  TORCH_CHECK(shifts.sizes() == torch::IntArrayRef({images.size(0), 2}),
              "shift_images: shifts must be [B, 2]");
  const auto options = torch::TensorOptions().dtype(torch::kFloat).device(images.device());
  if (pad == 0) return images.to(options);
  TORCH_CHECK(shifts.abs().max().item<double>() <= pad, "shift_images: shifts outside [-pad, pad]");
  // One shift per sample moves every pixel by the same amount, so bilinear
  // resampling of the padded image is a blend of two row windows, then of two
  // column windows. Gathering rows with clamped indices is the padding; no
  // padded copy of the batch is made (on a CPU that copy and a general grid
  // sampler cost more than the encoder's forward pass).
  const torch::Tensor s = shifts.to(torch::kCPU, torch::kDouble).contiguous();
  const auto shift = s.accessor<double, 2>();
  torch::Tensor out = torch::empty(images.sizes(), options);
  for (int64_t i = 0; i < images.size(0); ++i) {
    const torch::Tensor rows = shift_along(images[i], 1, shift[i][1]);
    out[i].copy_(shift_along(rows, 2, shift[i][0]));
  }
  return out;
}

torch::Tensor draw_shifts(int64_t batch, int pad, bool subpixel, at::Generator& generator) {
  if (subpixel) return torch::rand({batch, 2}, generator).mul(2.0 * pad).sub(pad);
  return torch::randint(-pad, pad + 1, {batch, 2}, generator).to(torch::kFloat);
}

torch::Tensor random_shift(const torch::Tensor& images, int pad, bool subpixel,
                           at::Generator& generator) {
  return shift_images(images, draw_shifts(images.size(0), pad, subpixel, generator), pad);
}

}  // namespace rltsc_agent
