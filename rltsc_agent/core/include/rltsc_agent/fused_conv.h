#pragma once

// An encoder convolution with the element-wise ops that follow it (the
// residual sum, ReLU) done inside oneDNN's convolution, as its post-ops,
// where torch would make one more pass over a 128x32x42x42 map for each
// (~0.7 ms apiece). CPU, bf16 NHWC activations, channels-last weights; built
// where oneDNN's headers are (Debian's libdnnl-dev, the library libtorch
// itself runs its convolutions on), else `fused_conv_applies` is false.

#include <torch/torch.h>

namespace rltsc_agent {

/// Whether this build has oneDNN's headers, so that fused_conv can run.
bool fused_conv_built();

/// Whether `fused_conv` takes this input and convolution: built with oneDNN,
/// a CPU bf16 channels-last input, a channels-last fp32 weight with a bias,
/// no dilation or groups.
bool fused_conv_applies(const torch::Tensor& input, const torch::nn::Conv2dImpl& conv);

/// relu?(conv(input) + residual?) in one oneDNN convolution, with autograd:
/// the backward is torch's convolution backward (what autocast's bf16
/// convolution runs) after ReLU's mask for the input's gradient, and for the
/// weight's and bias's too, or, with `own_weight_grad`, conv_weight_grad
/// (conv_weight_grad.h) where it applies; it passes the gradient on to the
/// residual. The convolution's weight and bias are cast to bf16 as autocast
/// casts them. `residual`: undefined, or the output's shape and layout.
/// Values: ReLU alone is torch's bit for bit; with a residual the sum is
/// rounded to bf16 once (torch rounds the convolution, then the sum).
torch::Tensor fused_conv(const torch::Tensor& input, torch::nn::Conv2dImpl& conv,
                         const torch::Tensor& residual, bool relu, bool own_weight_grad = false);

}  // namespace rltsc_agent
