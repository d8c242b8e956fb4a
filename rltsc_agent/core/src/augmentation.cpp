#include "rltsc_agent/augmentation.h"

namespace rltsc_agent {

torch::Tensor shift_images(const torch::Tensor& images, const torch::Tensor& shifts, int pad) {
  TORCH_CHECK(images.dim() == 4, "shift_images: images must be [B, C, H, W]");
  TORCH_CHECK(shifts.sizes() == torch::IntArrayRef({images.size(0), 2}),
              "shift_images: shifts must be [B, 2]");
  const int64_t b = images.size(0), h = images.size(2), w = images.size(3);
  const auto options = torch::TensorOptions().dtype(torch::kFloat).device(images.device());
  torch::Tensor x = images.to(options);
  if (pad == 0) return x;
  x = torch::replication_pad2d(x, {pad, pad, pad, pad});
  const int64_t hp = h + 2 * pad, wp = w + 2 * pad;
  // Sample positions in padded pixel indices, normalised for
  // align_corners=true: index 0 -> -1, index (size - 1) -> +1.
  torch::Tensor s = shifts.to(options);
  torch::Tensor cols = torch::arange(w, options).add(pad).view({1, 1, w}) + s.select(1, 0).view({b, 1, 1});
  torch::Tensor rows = torch::arange(h, options).add(pad).view({1, h, 1}) + s.select(1, 1).view({b, 1, 1});
  torch::Tensor grid_x = cols.mul(2.0 / (wp - 1)).sub(1.0).expand({b, h, w});
  torch::Tensor grid_y = rows.mul(2.0 / (hp - 1)).sub(1.0).expand({b, h, w});
  torch::Tensor grid = torch::stack({grid_x, grid_y}, 3);
  return torch::grid_sampler(x, grid, /*interpolation bilinear*/ 0, /*padding border*/ 1,
                             /*align_corners*/ true);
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
