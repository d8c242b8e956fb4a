#pragma once

// A bf16 convolution's weight and bias gradients in the core's own
// AVX512-BF16 loop, for the encoders' convolutions on the CPU. oneDNN 2.6
// (Debian's, the one libtorch runs on) computes them in its older `jit_bf16`
// kernel at ~0.67 of a bf16 matrix product's rate for the 32->32
// convolutions and ~0.25 for the 9-channel stem; they are ~30% of an update.
//
// The products pair two images: vdpbf16ps multiplies pairs of adjacent bf16
// values, and the sum of a weight gradient runs over pixels, so both maps are
// first interleaved image by image (2m, 2m+1) into one scratch pass, which
// every tap then reads with no transposition. Accumulation is fp32
// throughout (oneDNN's result is rounded to bf16 on the way out).

#include <torch/torch.h>

#include <utility>

namespace rltsc_agent {

/// Whether this build runs the loop on this CPU: x86-64 with AVX512-BF16.
bool conv_weight_grad_runs_here();

/// Whether conv_weight_grad takes these: it runs here (above); a bf16
/// channels-last `input` [N, C, H, W] with C a multiple of 8 or at most 12;
/// a bf16 channels-last `grad_output` [N, 32, OH, OW] of the convolution
/// with a square `kernel`, `stride` and `padding` (no dilation, no groups).
bool conv_weight_grad_applies(const torch::Tensor& input, const torch::Tensor& grad_output, int64_t kernel,
                              int64_t stride, int64_t padding);

/// The gradients of that convolution's weight, fp32 [32, C, kernel, kernel]
/// channels-last (the encoders' weight layout), and of its bias, fp32 [32].
std::pair<torch::Tensor, torch::Tensor> conv_weight_grad(const torch::Tensor& input,
                                                         const torch::Tensor& grad_output, int64_t kernel,
                                                         int64_t stride, int64_t padding);

}  // namespace rltsc_agent
