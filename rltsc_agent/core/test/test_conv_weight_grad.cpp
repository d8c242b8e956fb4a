#include <gtest/gtest.h>

#include <string>

#include "rltsc_agent/conv_weight_grad.h"

namespace rltsc_agent {
namespace {

torch::Tensor bf16_nhwc(const torch::Tensor& values) {
  return values.to(torch::kBFloat16).contiguous(torch::MemoryFormat::ChannelsLast);
}

struct Shape {
  int64_t batch, channels, size, kernel, stride, padding;
  std::string name() const {
    return "batch " + std::to_string(batch) + ", " + std::to_string(channels) + " channels, " +
           std::to_string(size) + "x" + std::to_string(size) + ", kernel " + std::to_string(kernel) +
           ", stride " + std::to_string(stride) + ", padding " + std::to_string(padding);
  }
};

// The weight and bias gradients of the bf16 values, exactly (fp64), and the
// same of their magnitudes: the scale of the fp32 sum's rounding.
struct Exact {
  torch::Tensor weight, bias, weight_scale, bias_scale;
};

Exact exact_gradients(const torch::Tensor& input, const torch::Tensor& grad_output, const Shape& s) {
  auto gradients = [&](const torch::Tensor& x, const torch::Tensor& dy) {
    const torch::Tensor weight = torch::zeros({32, s.channels, s.kernel, s.kernel}, torch::kDouble);
    return at::convolution_backward(dy.contiguous(), x.contiguous(), weight, at::OptionalIntArrayRef(32),
                                    {s.stride, s.stride}, {s.padding, s.padding}, {1, 1}, false, {0, 0}, 1,
                                    {false, true, true});
  };
  const torch::Tensor x = input.to(torch::kDouble), dy = grad_output.to(torch::kDouble);
  const auto [unused, weight, bias] = gradients(x, dy);
  const auto [unused_scale, weight_scale, bias_scale] = gradients(x.abs(), dy.abs());
  return {weight, bias, weight_scale, bias_scale};
}

TEST(ConvWeightGrad, MatchesTheExactSumOfTheBf16ProductsForEveryShapeTheEncodersUse) {
  if (!conv_weight_grad_runs_here()) GTEST_SKIP() << "this CPU has no AVX512-BF16";
  const Shape shapes[] = {
      {5, 32, 9, 3, 1, 1},   // a residual block's; an odd batch: the last image pairs with zeros
      {4, 9, 20, 3, 2, 1},   // the residual encoder's stem (20 x 9 values a row: a tail past 32)
      {3, 9, 21, 3, 2, 0},   // CURL's stem
      {2, 16, 11, 3, 1, 0},  // two tiles of eight channels
      {6, 32, 7, 1, 1, 0},   // a 1x1 kernel
  };
  torch::manual_seed(5);
  for (const Shape& s : shapes) {
    SCOPED_TRACE(s.name());
    const int64_t out = (s.size + 2 * s.padding - s.kernel) / s.stride + 1;
    const torch::Tensor input = bf16_nhwc(torch::relu(torch::randn({s.batch, s.channels, s.size, s.size})));
    const torch::Tensor grad_output = bf16_nhwc(torch::randn({s.batch, 32, out, out}) * 1e-2);
    ASSERT_TRUE(conv_weight_grad_applies(input, grad_output, s.kernel, s.stride, s.padding));
    const auto [weight, bias] = conv_weight_grad(input, grad_output, s.kernel, s.stride, s.padding);
    const Exact exact = exact_gradients(input, grad_output, s);
    ASSERT_EQ(weight.sizes(), exact.weight.sizes());
    EXPECT_TRUE(weight.is_contiguous(torch::MemoryFormat::ChannelsLast));  // the encoders' weights
    EXPECT_EQ(weight.scalar_type(), torch::kFloat);
    EXPECT_GT(exact.weight.abs().max().item<double>(), 1e-3);
    // fp32 sums of exact products: off by a few fp32 roundings of the sum of
    // magnitudes; a tap, an image or a channel in the wrong place is off by
    // whole products.
    const torch::Tensor weight_error = (weight.to(torch::kDouble) - exact.weight).abs();
    EXPECT_TRUE((weight_error <= 1e-6 * exact.weight_scale + 1e-12).all().item<bool>())
        << "largest error " << weight_error.max().item<double>();
    const torch::Tensor bias_error = (bias.to(torch::kDouble) - exact.bias).abs();
    EXPECT_TRUE((bias_error <= 1e-6 * exact.bias_scale + 1e-12).all().item<bool>())
        << "largest error " << bias_error.max().item<double>();
  }
}

TEST(ConvWeightGrad, IsCloserToTheExactSumThanOneDnnsBf16Result) {
  const torch::Tensor input = bf16_nhwc(torch::relu(torch::randn({8, 32, 12, 12})));
  const torch::Tensor grad_output = bf16_nhwc(torch::randn({8, 32, 12, 12}));
  if (!conv_weight_grad_runs_here()) GTEST_SKIP() << "this CPU has no AVX512-BF16";
  const auto [weight, bias] = conv_weight_grad(input, grad_output, 3, 1, 1);
  const torch::Tensor low_weight = bf16_nhwc(torch::zeros({32, 32, 3, 3}));
  const auto onednn = at::convolution_backward(grad_output, input, low_weight, at::OptionalIntArrayRef(32),
                                               {1, 1}, {1, 1}, {1, 1}, false, {0, 0}, 1, {false, true, true});
  const Exact exact = exact_gradients(input, grad_output, {8, 32, 12, 3, 1, 1});
  const double ours = (weight.to(torch::kDouble) - exact.weight).abs().max().item<double>();
  const double theirs = (std::get<1>(onednn).to(torch::kDouble) - exact.weight).abs().max().item<double>();
  EXPECT_GT(theirs, 0.0);
  EXPECT_LT(ours, 0.05 * theirs);
  // And both are the same gradient: within a bf16 step of each other.
  EXPECT_TRUE(torch::allclose(weight, std::get<1>(onednn).to(torch::kFloat), 1.0 / 128, 1e-3));
}

TEST(ConvWeightGrad, RefusesWhatItCannotTakeAndSaysWhy) {
  const torch::Tensor input = bf16_nhwc(torch::randn({2, 32, 8, 8}));
  const torch::Tensor grad_output = bf16_nhwc(torch::randn({2, 32, 8, 8}));
  if (!conv_weight_grad_runs_here()) GTEST_SKIP() << "this CPU has no AVX512-BF16";
  const torch::Tensor sixteen_filters = bf16_nhwc(torch::randn({2, 16, 8, 8}));
  const torch::Tensor thirteen_channels = bf16_nhwc(torch::randn({2, 13, 8, 8}));
  EXPECT_FALSE(conv_weight_grad_applies(input.to(torch::kFloat), grad_output, 3, 1, 1));
  EXPECT_FALSE(conv_weight_grad_applies(input.contiguous(), grad_output, 3, 1, 1));  // NCHW
  EXPECT_FALSE(conv_weight_grad_applies(input, sixteen_filters, 3, 1, 1));
  EXPECT_FALSE(conv_weight_grad_applies(thirteen_channels, grad_output, 3, 1, 1));
  // An output gradient of another padding, stride or batch:
  EXPECT_FALSE(conv_weight_grad_applies(input, grad_output, 3, 1, 0));
  EXPECT_FALSE(conv_weight_grad_applies(input, grad_output, 3, 2, 1));
  EXPECT_FALSE(conv_weight_grad_applies(input, grad_output.narrow(0, 0, 1), 3, 1, 1));
  try {
    conv_weight_grad(input, grad_output, 3, 1, 0);
    FAIL() << "no error for an output gradient of the wrong size";
  } catch (const c10::Error& error) {
    const std::string message = error.what();
    EXPECT_NE(message.find("padding 0"), std::string::npos) << message;
    EXPECT_NE(message.find("[2, 32, 8, 8]"), std::string::npos) << message;
  }
}

}  // namespace
}  // namespace rltsc_agent
