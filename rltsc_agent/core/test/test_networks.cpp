#include <gtest/gtest.h>

#include <cmath>

#include "rltsc_agent/augmentation.h"
#include "rltsc_agent/conv_weight_grad.h"
#include "rltsc_agent/fused_conv.h"
#include "rltsc_agent/networks.h"

namespace rltsc_agent {
namespace {

double normal_cdf(double x) { return 0.5 * std::erfc(-x / std::sqrt(2.0)); }

TEST(Networks, SquashedGaussianLogProbMatchesNumericalDensity) {
  // Density of a = tanh(u), u ~ N(mu, sigma): P(a-d < A < a+d) / 2d.
  const double mu = 0.3, log_std = -0.4, sigma = std::exp(log_std);
  for (double u : {-2.0, -0.5, 0.0, 0.7, 1.5}) {
    const double a = std::tanh(u), d = 1e-5;
    const double mass =
        normal_cdf((std::atanh(a + d) - mu) / sigma) - normal_cdf((std::atanh(a - d) - mu) / sigma);
    const double numerical = std::log(mass / (2 * d));
    const auto analytic = squashed_gaussian_log_prob(torch::tensor({{u}}, torch::kDouble),
                                                     torch::tensor({{mu}}, torch::kDouble),
                                                     torch::tensor({{log_std}}, torch::kDouble));
    EXPECT_NEAR(analytic.item<double>(), numerical, 1e-4) << "u = " << u;
  }
}

TEST(Networks, LogProbSumsOverDimensionsAndStaysFiniteWhenSaturated) {
  const auto u = torch::tensor({{0.2, 30.0}}, torch::kDouble);
  const auto mu = torch::zeros({1, 2}, torch::kDouble), log_std = torch::zeros({1, 2}, torch::kDouble);
  const auto joint = squashed_gaussian_log_prob(u, mu, log_std);
  const auto first = squashed_gaussian_log_prob(u.slice(1, 0, 1), mu.slice(1, 0, 1), log_std.slice(1, 0, 1));
  const auto second = squashed_gaussian_log_prob(u.slice(1, 1, 2), mu.slice(1, 1, 2), log_std.slice(1, 1, 2));
  EXPECT_NEAR(joint.item<double>(), first.item<double>() + second.item<double>(), 1e-9);
  EXPECT_TRUE(std::isfinite(joint.item<double>()));  // 1 - tanh(30)^2 underflows in float
}

TEST(Networks, CurlsLogProbIsItsFormulaAndSaturatesAtItsEpsilon) {
  // One dimension, eps = 0.5, log_std = -0.4, u = 0.3 + 0.5 exp(-0.4) = 0.63516...:
  // -eps^2/2 - log_std - log(2 pi)/2 - log(1 - tanh(u)^2 + 1e-6), by hand.
  const double eps = 0.5, log_std = -0.4, u = 0.3 + eps * std::exp(log_std);
  const double by_hand =
      -0.125 + 0.4 - 0.5 * std::log(2 * M_PI) - std::log(1 - std::tanh(u) * std::tanh(u) + 1e-6);
  const auto curl = curl_squashed_gaussian_log_prob(torch::tensor({{eps}}, torch::kDouble),
                                                    torch::tensor({{log_std}}, torch::kDouble),
                                                    torch::tanh(torch::tensor({{u}}, torch::kDouble)));
  EXPECT_NEAR(curl.item<double>(), by_hand, 1e-12);
  // Unsaturated, it is the exact density but for the 1e-6 inside the log.
  const auto exact =
      squashed_gaussian_log_prob(torch::tensor({{u}}, torch::kDouble), torch::tensor({{0.3}}, torch::kDouble),
                                 torch::tensor({{log_std}}, torch::kDouble));
  EXPECT_NEAR(curl.item<double>(), exact.item<double>(), 1e-5);
  // Saturated (tanh rounds to 1), CURL's Jacobian term stops at -log(1e-6).
  const auto saturated =
      curl_squashed_gaussian_log_prob(torch::zeros({1, 1}), torch::zeros({1, 1}), torch::ones({1, 1}));
  EXPECT_NEAR(saturated.item<double>(), -0.5 * std::log(2 * M_PI) - std::log(1e-6), 1e-3);
}

TEST(Networks, ActorUsesCurlsLogProbWhenAsked) {
  torch::manual_seed(3);
  Actor actor(4, 2, 16, -10, 2);
  const torch::Tensor feature = torch::randn({5, 4}), noise = torch::randn({5, 2});
  const PolicyOutput exact = actor->forward(feature, noise);
  actor->curl_log_prob = true;
  const PolicyOutput curl = actor->forward(feature, noise);
  EXPECT_TRUE(torch::equal(exact.action, curl.action));
  const auto chunks = actor->trunk->forward(feature).chunk(2, 1);
  const torch::Tensor log_std = -10 + 0.5 * 12 * (torch::tanh(chunks[1]) + 1.0);
  EXPECT_TRUE(torch::allclose(curl.log_prob, curl_squashed_gaussian_log_prob(noise, log_std, curl.action)));
  EXPECT_FALSE(torch::equal(curl.log_prob, exact.log_prob));
}

TEST(Networks, EncoderSizesComeFromADummyForward) {
  Encoder curl(true, 9, 84, 84, 50, 0);
  EXPECT_EQ(curl->flat_dim, 35 * 35 * 32);
  Encoder residual(false, 9, 84, 84, 50, 2);
  EXPECT_EQ(residual->flat_dim, 42 * 42 * 32);
  Encoder small(false, 9, 20, 24, 7, 1);
  const auto out = small->forward(torch::randint(0, 256, {3, 9, 20, 24}, torch::kUInt8));
  EXPECT_EQ(out.sizes(), torch::IntArrayRef({3, 7}));
  // LayerNorm output: zero mean per row.
  EXPECT_NEAR(out.mean(1).abs().max().item<float>(), 0.0f, 1e-5);
}

TEST(Networks, ChunkedEncodingEqualsWholeBatch) {
  Encoder encoder(false, 9, 16, 16, 8, 1);
  const auto x = torch::randint(0, 256, {10, 9, 16, 16}, torch::kUInt8);
  const auto whole = encoder->forward(x);
  encoder->chunk = 3;
  EXPECT_TRUE(torch::allclose(encoder->forward(x), whole, 1e-5, 1e-5));
}

TEST(Networks, ChannelsLastChangesLayoutNotValues) {
  torch::manual_seed(3);
  Encoder encoder(false, 9, 20, 20, 8, 1);
  const auto x = torch::randint(0, 256, {4, 9, 20, 20}, torch::kUInt8);
  const auto nchw = encoder->forward(x);
  const auto parameters_before = encoder->stem->weight.clone();
  encoder->use_channels_last();
  EXPECT_TRUE(encoder->stem->weight.is_contiguous(torch::MemoryFormat::ChannelsLast));
  EXPECT_TRUE(torch::equal(encoder->stem->weight, parameters_before));
  EXPECT_TRUE(torch::allclose(encoder->forward(x), nchw, 1e-4, 1e-5));
  // bf16 autocast: close to fp32 (bf16 keeps ~3 significant digits), output still fp32.
  encoder->bf16 = true;
  const auto low = encoder->forward(x);
  // An input made in its format by the augmentation encodes the same.
  EXPECT_EQ(encoder->input_format().dtype, torch::kBFloat16);
  EXPECT_TRUE(encoder->input_format().channels_last);
  EXPECT_TRUE(torch::equal(
      encoder->forward_input(shift_images_as(x, torch::zeros({4, 2}), 0, encoder->input_format())), low));
  EXPECT_EQ(low.scalar_type(), torch::kFloat);
  EXPECT_LT((low - nchw).abs().max().item<float>(), 0.1f);
  EXPECT_GT(torch::cosine_similarity(low.flatten(), nchw.flatten(), 0).item<float>(), 0.999f);
}

// Two bf16 NHWC encoders with the same weights, one with ReLU and the sums
// inside oneDNN's convolutions.
struct FusedPair {
  Encoder plain{nullptr}, fused{nullptr};
  FusedPair(bool curl, int blocks) {
    torch::manual_seed(11);
    plain = Encoder(curl, 9, 20, 20, 8, blocks);
    initialize_weights(*plain);
    fused = Encoder(curl, 9, 20, 20, 8, blocks);
    soft_update(*fused, *plain, 1.0);
    for (Encoder* e : {&plain, &fused}) {
      (*e)->bf16 = true;
      (*e)->use_channels_last();
      // Biases are zero after initialisation; make them count.
      torch::NoGradGuard no_grad;
      for (auto& p : (*e)->named_parameters()) {
        if (p.key().find("bias") != std::string::npos)
          p.value().copy_(torch::linspace(-0.2, 0.2, p.value().numel()));
      }
    }
    fused->fused_convolutions = true;
    fused->own_weight_gradients = true;  // where the CPU runs it (conv_weight_grad_runs_here)
  }
  torch::Tensor input(int64_t batch) const {
    const auto pixels = torch::randint(0, 256, {batch, 9, 20, 20}, torch::kUInt8);
    return shift_images_as(pixels, torch::zeros({batch, 2}), 0, plain->input_format());
  }
};

// With ReLU alone (CURL's stack: every convolution is followed by one) the
// fused encoder is torch's ops bit for bit, values and data gradients: ReLU
// of the rounded value is the rounded ReLU, and the backward is the same ops.
// The convolutions' weight and bias gradients come from the core's own loop
// where it runs (conv_weight_grad.h): fp32 sums where torch rounds its to
// bf16, so within a bf16 step of torch's.
TEST(Networks, FusedConvolutionsWithReluAloneAreTorchsOpsBitForBit) {
  if (!fused_conv_built()) GTEST_SKIP() << "built without oneDNN's headers";
  FusedPair pair(true, 0);
  const torch::Tensor x = pair.input(4);
  ASSERT_TRUE(fused_conv_applies(x, *pair.fused->stem));
  const EncoderOutput a = pair.plain->encode_input(x), b = pair.fused->encode_input(x);
  EXPECT_EQ(b.conv.scalar_type(), torch::kBFloat16);
  EXPECT_TRUE(b.conv.is_contiguous(torch::MemoryFormat::ChannelsLast));
  EXPECT_GT((a.conv > 0).sum().item<int64_t>(), 0);
  EXPECT_GT((a.conv == 0).sum().item<int64_t>(), 0);  // ReLU clipped some
  EXPECT_TRUE(torch::equal(a.conv, b.conv));
  const torch::Tensor weights = torch::randn({4, 8});
  (a.feature * weights).sum().backward();
  (b.feature * weights).sum().backward();
  const auto plain = pair.plain->named_parameters(), fused = pair.fused->named_parameters();
  for (const auto& p : plain) {
    SCOPED_TRACE(p.key());
    ASSERT_TRUE(fused[p.key()].grad().defined());
    EXPECT_GT(p.value().grad().abs().max().item<float>(), 0.0f);
    const bool convolution =
        p.key().find("fc.") == std::string::npos && p.key().find("norm.") == std::string::npos;
    if (convolution && conv_weight_grad_runs_here()) {
      EXPECT_FALSE(torch::equal(fused[p.key()].grad(), p.value().grad()));  // fp32, not rounded
      EXPECT_TRUE(torch::allclose(fused[p.key()].grad(), p.value().grad(), 1.0 / 128, 1e-6));
    } else {
      EXPECT_TRUE(torch::equal(fused[p.key()].grad(), p.value().grad()));
    }
    EXPECT_EQ(fused[p.key()].grad().strides(), p.value().strides());  // FusedAdam's one pass
  }
}

// With the residual blocks the sum is rounded to bf16 once instead of
// twice. Against the same encoder in fp32, the fused one is as close as
// torch's bf16 ops are, in its conv map and in every gradient.
TEST(Networks, FusedResidualSumsAreAsCloseToFp32AsTorchsBf16) {
  if (!fused_conv_built()) GTEST_SKIP() << "built without oneDNN's headers";
  auto cosine = [](const torch::Tensor& a, const torch::Tensor& b) {
    return torch::cosine_similarity(a.flatten().to(torch::kDouble), b.flatten().to(torch::kDouble), 0)
        .item<double>();
  };
  for (int blocks : {0, 1, 2}) {
    SCOPED_TRACE("blocks " + std::to_string(blocks));
    FusedPair pair(false, blocks);
    Encoder reference(false, 9, 20, 20, 8, blocks);
    soft_update(*reference, *pair.plain, 1.0);
    const torch::Tensor x = pair.input(8);
    const EncoderOutput exact = reference->encode_input(x.to(torch::kFloat).contiguous());
    const EncoderOutput a = pair.plain->encode_input(x), b = pair.fused->encode_input(x);
    const torch::Tensor plain_error = (a.conv.to(torch::kFloat) - exact.conv).abs();
    const torch::Tensor fused_error = (b.conv.to(torch::kFloat) - exact.conv).abs();
    EXPECT_GT(plain_error.max().item<float>(), 0.0f);
    EXPECT_LE(fused_error.mean().item<float>(), 1.1f * plain_error.mean().item<float>());
    EXPECT_LE(fused_error.max().item<float>(), 1.5f * plain_error.max().item<float>());
    const torch::Tensor weights = torch::randn({8, 8});
    (exact.feature * weights).sum().backward();
    (a.feature * weights).sum().backward();
    (b.feature * weights).sum().backward();
    const auto exact_parameters = reference->named_parameters();
    const auto fused = pair.fused->named_parameters();
    for (const auto& p : pair.plain->named_parameters()) {
      SCOPED_TRACE(p.key());
      const torch::Tensor g = exact_parameters[p.key()].grad(), h = fused[p.key()].grad();
      ASSERT_TRUE(h.defined());
      EXPECT_EQ(h.strides(), p.value().strides());  // FusedAdam's one pass
      const double plain_cosine = cosine(p.value().grad(), g), fused_cosine = cosine(h, g);
      EXPECT_GT(plain_cosine, 0.98);
      EXPECT_GT(fused_cosine, plain_cosine - 0.003) << "torch's bf16: " << plain_cosine;
    }
  }
}

TEST(Networks, FusedConvolutionRefusesWhatItCannotTake) {
  if (!fused_conv_built()) GTEST_SKIP() << "built without oneDNN's headers";
  FusedPair pair(false, 1);
  const torch::Tensor x = pair.input(2);
  auto& conv = *pair.fused->convs[0]->as<torch::nn::Conv2d>();
  EXPECT_FALSE(fused_conv_applies(x.to(torch::kFloat), *pair.fused->stem));     // fp32 input
  EXPECT_FALSE(fused_conv_applies(x.contiguous(), *pair.fused->stem));          // NCHW input
  EXPECT_FALSE(fused_conv_applies(x, *Encoder(false, 9, 20, 20, 8, 1)->stem));  // NCHW weight
  const torch::Tensor map = pair.fused->stem->forward(x.to(torch::kFloat))
                                .to(torch::kBFloat16)
                                .contiguous(torch::MemoryFormat::ChannelsLast);
  EXPECT_NO_THROW(fused_conv(map, conv, map, true));
  try {
    fused_conv(map, conv, map.narrow(0, 0, 1).contiguous(torch::MemoryFormat::ChannelsLast), true);
    ADD_FAILURE() << "a residual of another shape was taken";
  } catch (const c10::Error& error) {
    EXPECT_NE(std::string(error.what()).find("residual"), std::string::npos) << error.what();
  }
  EXPECT_THROW(fused_conv(map.contiguous(), conv, torch::Tensor(), true), c10::Error);
}

// The fc reads an NHWC map in (h, w, c) order with its columns permuted:
// the same values and the same gradients, in the weight's own NCHW order.
TEST(Networks, ChannelsLastFlattenKeepsTheFcsValuesAndGradients) {
  torch::manual_seed(5);
  Encoder nchw(false, 6, 12, 12, 8, 1);
  initialize_weights(*nchw);
  Encoder nhwc(false, 6, 12, 12, 8, 1);
  soft_update(*nhwc, *nchw, 1.0);
  nhwc->use_channels_last();
  const auto x = torch::randint(0, 256, {3, 6, 12, 12}, torch::kUInt8);
  const auto weights = torch::randn({3, 8});
  const EncoderOutput plain = nchw->encode(x), permuted = nhwc->encode(x);
  EXPECT_TRUE(plain.conv.is_contiguous());
  EXPECT_TRUE(permuted.conv.is_contiguous(torch::MemoryFormat::ChannelsLast));
  EXPECT_FALSE(permuted.conv.is_contiguous());
  EXPECT_TRUE(torch::allclose(permuted.feature, plain.feature, 1e-4, 1e-5));
  (plain.feature * weights).sum().backward();
  (permuted.feature * weights).sum().backward();
  EXPECT_GT(nchw->fc->weight.grad().abs().max().item<float>(), 1e-3f);
  EXPECT_TRUE(torch::allclose(nhwc->fc->weight.grad(), nchw->fc->weight.grad(), 1e-4, 1e-5));
  EXPECT_TRUE(torch::allclose(nhwc->stem->weight.grad(), nchw->stem->weight.grad(), 1e-3, 1e-5));
  // A head on the map reads both layouts alike (the actor's own head).
  FeatureHead head(nchw->flat_dim, 5, false);
  initialize_weights(*head);
  const auto map = torch::randn({2, 32, 6, 6});
  EXPECT_TRUE(torch::allclose(head->forward(map.contiguous(torch::MemoryFormat::ChannelsLast)),
                              head->forward(map), 1e-4, 1e-5));
}

// The bf16 reorder of the fc's columns is torch's permuted cast bit for bit,
// forward and gradient, rounding ties, NaN, infinities and denormals included.
TEST(Networks, Bf16NhwcColumnsAreTorchsPermutedCastBitForBit) {
  torch::manual_seed(6);
  const int64_t out = 5, channels = 6, positions = 4 * 3;
  torch::Tensor values = torch::randn({out, channels * positions}) * 10;
  const float specials[] = {NAN, INFINITY, -INFINITY, -0.0f, 1e-40f, 3.4e38f,
                            // ties: 1 + 2^-8 rounds to even (down), 1 + 3 * 2^-8 up
                            1.00390625f, 1.01171875f, -1.00390625f};
  for (size_t i = 0; i < sizeof specials / sizeof specials[0]; ++i) values.view(-1)[7 * i + 3] = specials[i];
  const torch::Tensor fast_weight = values.clone().requires_grad_();
  const torch::Tensor torch_weight = values.clone().requires_grad_();
  const torch::Tensor fast = nhwc_columns(fast_weight, channels, torch::kBFloat16);
  const torch::Tensor reference = torch_weight.view({out, channels, positions})
                                      .permute({0, 2, 1})
                                      .to(torch::kBFloat16, false, true, torch::MemoryFormat::Contiguous)
                                      .view({out, -1});
  ASSERT_EQ(fast.scalar_type(), torch::kBFloat16);
  ASSERT_EQ(fast.sizes(), reference.sizes());
  EXPECT_TRUE(torch::equal(fast.view(torch::kShort), reference.view(torch::kShort)));
  EXPECT_NE(torch::isnan(fast).sum().item<int64_t>(), 0);
  torch::Tensor grad = torch::randn({out, channels * positions}).to(torch::kBFloat16);
  grad.view(-1)[0] = NAN;
  grad.view(-1)[1] = -INFINITY;
  fast.backward(grad);
  reference.backward(grad);
  ASSERT_EQ(fast_weight.grad().scalar_type(), torch::kFloat);
  EXPECT_TRUE(torch::equal(fast_weight.grad().view(torch::kInt), torch_weight.grad().view(torch::kInt)));
  // Not the identity: a column moved.
  EXPECT_FALSE(torch::equal(fast.to(torch::kFloat), values.to(torch::kBFloat16).to(torch::kFloat)));
  // A channel count that does not divide the columns is refused, naming it.
  try {
    nhwc_columns(values, 7, torch::kBFloat16);
    ADD_FAILURE() << "no error for 7 channels of 72 columns";
  } catch (const c10::Error& error) {
    EXPECT_NE(std::string(error.what()).find("C = 7"), std::string::npos) << error.what();
  }
}

// A pass without a graph reuses the permuted weight only while the weight is
// the same: after an optimiser step, an in-place write or a new storage it
// is made again; a pass with a graph always makes its own.
TEST(Networks, NhwcColumnsCacheReusesOnlyAnUnchangedWeight) {
  torch::manual_seed(7);
  torch::nn::Linear fc(6 * 4, 3);
  NhwcColumnsCache cache;
  auto fresh = [&] { return nhwc_columns(fc->weight, 6, torch::kBFloat16).detach(); };
  auto no_grad_get = [&] {
    torch::NoGradGuard no_grad;
    return cache.get(fc->weight, 6, torch::kBFloat16);
  };
  const torch::Tensor online = cache.get(fc->weight, 6, torch::kBFloat16);
  EXPECT_TRUE(online.requires_grad());
  const torch::Tensor reused = no_grad_get();
  EXPECT_FALSE(reused.requires_grad());
  EXPECT_EQ(reused.data_ptr(), online.data_ptr());  // the same values, not remade
  EXPECT_EQ(no_grad_get().data_ptr(), online.data_ptr());
  EXPECT_NE(cache.get(fc->weight, 6, torch::kBFloat16).data_ptr(), online.data_ptr());  // a graph: its own

  torch::optim::Adam adam(fc->parameters(), torch::optim::AdamOptions(0.1));
  fc->weight.sum().backward();
  adam.step();
  const torch::Tensor after_step = no_grad_get();
  EXPECT_TRUE(torch::equal(after_step, fresh()));
  EXPECT_FALSE(torch::equal(after_step, reused));
  {
    torch::NoGradGuard no_grad;
    fc->weight.mul_(0.5);
  }
  EXPECT_TRUE(torch::equal(no_grad_get(), fresh()));
  fc->weight.set_data(torch::randn({3, 6 * 4}));  // a new storage, the version unchanged
  EXPECT_TRUE(torch::equal(no_grad_get(), fresh()));
  EXPECT_TRUE(torch::equal(no_grad_get(), fresh()));
  // fp32 (no bf16) goes through the same cache.
  torch::NoGradGuard no_grad;
  EXPECT_TRUE(torch::equal(cache.get(fc->weight, 6, torch::kFloat),
                           fc->weight.view({3, 6, 4}).permute({0, 2, 1}).reshape({3, -1})));
}

// bf16 hidden layers: outputs fp32 and within bf16's ~3 digits of the fp32
// pass, but not equal to it (the low precision is really in use); every
// parameter still gets an fp32 gradient.
TEST(Networks, Bf16MlpHiddenLayersKeepAnFp32Output) {
  torch::manual_seed(4);
  Critic critic(50, 2, 256);
  initialize_weights(*critic);
  const auto feature = torch::randn({16, 50}), action = torch::rand({16, 2}) * 2 - 1;
  const auto [exact, exact2] = critic->forward(feature, action);
  critic->bf16 = true;
  const auto [low, low2] = critic->forward(feature, action);
  EXPECT_EQ(low.scalar_type(), torch::kFloat);
  EXPECT_FALSE(torch::equal(low, exact));
  EXPECT_LT((low - exact).abs().max().item<float>(), 0.02f * exact.abs().max().item<float>() + 1e-3f);
  EXPECT_LT((low2 - exact2).abs().max().item<float>(), 0.02f * exact2.abs().max().item<float>() + 1e-3f);
  (low + low2).sum().backward();
  for (const auto& p : critic->parameters()) {
    ASSERT_TRUE(p.grad().defined());
    EXPECT_EQ(p.grad().scalar_type(), torch::kFloat);
    EXPECT_GT(p.grad().abs().sum().item<float>(), 0.0f);
  }
  // The actor's mean and log-std come out of its fp32 output layer.
  Actor actor(50, 2, 256, -10, 2);
  initialize_weights(*actor);
  const auto noise = torch::randn({16, 2});
  const PolicyOutput reference = actor->forward(feature, noise);
  actor->bf16 = true;
  const PolicyOutput policy = actor->forward(feature, noise);
  EXPECT_EQ(policy.log_prob.scalar_type(), torch::kFloat);
  EXPECT_LT((policy.mean_action - reference.mean_action).abs().max().item<float>(), 0.02f);
  EXPECT_LT((policy.log_prob - reference.log_prob).abs().max().item<float>(),
            0.02f * reference.log_prob.abs().max().item<float>());
}

TEST(Networks, Initialisation) {
  Encoder encoder(false, 9, 16, 16, 8, 1);
  initialize_weights(*encoder);
  const auto w = encoder->stem->weight;                       // [32, 9, 3, 3]
  EXPECT_EQ(w.select(3, 0).abs().sum().item<float>(), 0.0f);  // only the centre tap
  const auto centre = w.select(3, 1).select(2, 1);            // [32, 9]: orthogonal columns x gain
  EXPECT_TRUE(torch::allclose(centre.t().mm(centre), 2.0 * torch::eye(9), 1e-4, 1e-4));
  EXPECT_EQ(encoder->stem->bias.abs().sum().item<float>(), 0.0f);
  const auto fc = encoder->fc->weight;  // [8, flat]: orthonormal rows
  EXPECT_TRUE(torch::allclose(fc.mm(fc.t()), torch::eye(8), 1e-4, 1e-4));
}

TEST(Networks, SoftUpdateFormula) {
  torch::nn::Linear target(2, 2), source(2, 2);
  const auto old_target = target->weight.clone(), src = source->weight.clone();
  soft_update(*target, *source, 0.05);
  EXPECT_TRUE(torch::allclose(target->weight, 0.95 * old_target + 0.05 * src));
}

TEST(Networks, ActorBoundsAndDeterministicMean) {
  Actor actor(4, 2, 16, -10, 2);
  initialize_weights(*actor);
  const auto feature = torch::randn({5, 4});
  const auto out = actor->forward(feature, torch::zeros({5, 2}));
  EXPECT_TRUE(torch::allclose(out.action, out.mean_action));
  const auto noisy = actor->forward(feature * 50, torch::randn({5, 2}) * 10);
  EXPECT_LE(noisy.action.abs().max().item<float>(), 1.0f);
  EXPECT_TRUE(torch::isfinite(noisy.log_prob).all().item<bool>());
}

}  // namespace
}  // namespace rltsc_agent
