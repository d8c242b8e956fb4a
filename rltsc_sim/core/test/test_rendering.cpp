// Pixels: sizes, orientation, determinism, frame stacking, threads.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <thread>

#include "rltsc_sim/environment.h"

namespace rltsc_sim {
namespace {

EnvironmentConfig pixels(const std::string& task) {
  EnvironmentConfig config;
  config.task = task;
  return config;
}

// Pixels of the cartpole's orange ("self" material) in a row range.
int orange_pixels(const Image& image, int row_begin, int row_end) {
  int count = 0;
  for (int y = row_begin; y < row_end; ++y) {
    for (int x = 0; x < image.width; ++x) {
      const std::uint8_t* p = &image.rgb[(y * image.width + x) * 3];
      if (p[0] > 120 && p[0] > p[1] + 30 && p[1] > p[2] + 20) ++count;
    }
  }
  return count;
}

class EveryTaskPixels : public ::testing::TestWithParam<std::string> {};

TEST_P(EveryTaskPixels, FramesHaveTheConfiguredSizeAndChange) {
  Environment env(pixels(GetParam()));
  TimeStep step = env.reset(0);
  ASSERT_EQ(step.frame.width, 84);
  ASSERT_EQ(step.frame.height, 84);
  ASSERT_EQ(step.frame.rgb.size(), 84u * 84u * 3u);
  const Image first = step.frame;
  for (int i = 0; i < 20; ++i) step = env.step(std::vector<double>(env.spec().action_dim, 1.0));
  EXPECT_NE(step.frame.rgb, first.rgb) << "frame did not change with the state";
}

TEST_P(EveryTaskPixels, SameSeedSameFrames) {
  Environment a(pixels(GetParam())), b(pixels(GetParam()));
  TimeStep sa = a.reset(7), sb = b.reset(7);
  ASSERT_EQ(sa.frame, sb.frame);
  for (int i = 0; i < 5; ++i) {
    sa = a.step(std::vector<double>(a.spec().action_dim, -0.5));
    sb = b.step(std::vector<double>(b.spec().action_dim, -0.5));
    ASSERT_EQ(sa.frame, sb.frame);
  }
}

INSTANTIATE_TEST_SUITE_P(Tasks, EveryTaskPixels,
                         ::testing::Values("cartpole_swingup", "finger_spin", "reacher_easy", "cheetah_run",
                                           "walker_walk", "ball_in_cup_catch"));

TEST(Rendering, RowsAreTopFirst) {
  // The camera is level with the cart: a hanging pole shows below the image
  // centre, an upright pole above it.
  Environment env(pixels("cartpole_swingup"));
  env.reset(0);
  EnvironmentState state = env.save_state();
  const Image hanging = env.render(0, 84, 84);
  state.qpos[1] = 0.0;  // hinge upright
  env.restore_state(state);
  const Image upright = env.render(0, 84, 84);
  EXPECT_GT(orange_pixels(hanging, 48, 84), 3 * orange_pixels(hanging, 0, 36) + 10);
  EXPECT_GT(orange_pixels(upright, 0, 36), 3 * orange_pixels(upright, 48, 84) + 10);
}

TEST(Rendering, FrameStackShiftsOldestOut) {
  Environment env(pixels("cartpole_swingup"));
  const TimeStep first = env.reset(0);
  ASSERT_EQ(env.frames().size(), 3u);
  for (const Image& frame : env.frames()) EXPECT_EQ(frame, first.frame);
  const TimeStep second = env.step({1.0});
  const TimeStep third = env.step({1.0});
  EXPECT_EQ(env.frames()[0], first.frame);
  EXPECT_EQ(env.frames()[1], second.frame);
  EXPECT_EQ(env.frames()[2], third.frame);
  const auto stacked = env.stacked_pixels();
  ASSERT_EQ(stacked.size(), 84u * 84u * 9u);
  const size_t pixel = 84 * 40 + 42;
  for (int c = 0; c < 3; ++c) {
    EXPECT_EQ(stacked[pixel * 9 + c], first.frame.rgb[pixel * 3 + c]);
    EXPECT_EQ(stacked[pixel * 9 + 6 + c], third.frame.rgb[pixel * 3 + c]);
  }
}

TEST(Rendering, AnyCameraAndSize) {
  EnvironmentConfig config = pixels("walker_walk");
  config.camera = "side";
  config.image_width = 64;
  config.image_height = 48;
  Environment env(config);
  const TimeStep step = env.reset(0);
  EXPECT_EQ(step.frame.width, 64);
  EXPECT_EQ(step.frame.height, 48);
  const Image large = env.render(0, 320, 240);  // grows the offscreen buffer
  EXPECT_EQ(large.rgb.size(), 320u * 240u * 3u);
  const Image free_camera = env.render(-1, 32, 32);
  EXPECT_EQ(free_camera.rgb.size(), 32u * 32u * 3u);
  EXPECT_THROW(env.render(7, 32, 32), std::invalid_argument);
}

// ball_in_cup's string drawn as boxes (the fast default) against MuJoCo's
// own capsules, over frames of episodes with the string slack and taut:
// the same picture but for a few grey levels on a few pixels, and a string
// that is really drawn (hiding it differs more).
TEST(Rendering, TendonBoxesLookLikeMujocosCapsules) {
  Environment env(pixels("ball_in_cup_catch"));
  Physics scene(env.physics().path());  // the episode's states, rendered three ways
  auto show = [&] {
    const mjModel* m = env.physics().model();
    std::copy_n(env.physics().data()->qpos, m->nq, scene.data()->qpos);
    std::copy_n(env.physics().data()->qvel, m->nv, scene.data()->qvel);
    mj_forward(scene.model(), scene.data());
  };
  Renderer boxes(scene.model(), 84, 84, built_render_backend());
  Renderer capsules(scene.model(), 84, 84, built_render_backend());
  capsules.set_tendons_as_boxes(false);
  // Per pixel: where each drawing of the string differs from no string.
  auto differs = [](const Image& a, const Image& b, size_t pixel) {
    for (size_t c = 0; c < 3; ++c) {
      if (std::abs(int{a.rgb[3 * pixel + c]} - int{b.rgb[3 * pixel + c]}) > 32) return true;
    }
    return false;
  };
  double difference = 0, values = 0, capsule_string = 0, both = 0, box_only = 0;
  std::mt19937 random(5);
  std::uniform_real_distribution<double> action(-1.0, 1.0);
  for (int episode = 0; episode < 2; ++episode) {
    env.reset(episode);
    for (int step = 0; step < 60; ++step) {
      env.step({action(random), action(random)});
      if (step % 6 != 0) continue;
      show();
      const Image fast = boxes.render(scene.data(), 0, 84, 84);
      const Image exact = capsules.render(scene.data(), 0, 84, 84);
      scene.model()->tendon_width[0] = 0;  // no string at all
      const Image without = capsules.render(scene.data(), 0, 84, 84);
      scene.model()->tendon_width[0] = env.physics().model()->tendon_width[0];
      for (size_t i = 0; i < fast.rgb.size(); ++i)
        difference += std::abs(int{fast.rgb[i]} - int{exact.rgb[i]});
      values += static_cast<double>(fast.rgb.size());
      for (size_t p = 0; p < fast.rgb.size() / 3; ++p) {
        const bool by_capsules = differs(exact, without, p), by_boxes = differs(fast, without, p);
        capsule_string += by_capsules;
        both += by_capsules && by_boxes;
        box_only += by_boxes && !by_capsules;
      }
    }
  }
  EXPECT_LT(difference / values, 0.5) << "mean grey-level difference per value";
  ASSERT_GT(capsule_string, 100) << "the string is in the frames";
  EXPECT_GT(both / capsule_string, 0.8) << "the boxes draw the string where the capsules do";
  EXPECT_LT(box_only / capsule_string, 0.25) << "and hardly anywhere else";
  std::printf("string pixels %.0f, drawn by both %.0f, by the boxes only %.0f\n", capsule_string, both,
              box_only);
}

TEST(Rendering, UnknownCameraIsAnError) {
  EnvironmentConfig config = pixels("cartpole_swingup");
  config.camera = "overhead";
  EXPECT_THROW(Environment{config}, std::invalid_argument);
  config.camera = "3";
  EXPECT_THROW(Environment{config}, std::invalid_argument);
}

TEST(Rendering, SeparateEnvironmentsRenderOnSeparateThreads) {
  Environment sequential(pixels("finger_spin"));
  sequential.reset(1);
  const Image expected = sequential.step({0.5, -0.5}).frame;
  Image from_thread[2];
  std::thread workers[2];
  for (int t = 0; t < 2; ++t) {
    workers[t] = std::thread([&from_thread, t] {
      Environment env(pixels("finger_spin"));
      env.reset(1);
      from_thread[t] = env.step({0.5, -0.5}).frame;
    });
  }
  for (auto& worker : workers) worker.join();
  EXPECT_EQ(from_thread[0], expected);
  EXPECT_EQ(from_thread[1], expected);
}

TEST(Rendering, UnavailableBackendIsAnError) {
  EnvironmentConfig config = pixels("cartpole_swingup");
  config.render_backend =
      built_render_backend() == RenderBackend::kOsmesa ? RenderBackend::kEgl : RenderBackend::kOsmesa;
  EXPECT_THROW(Environment{config}, std::invalid_argument);
}

}  // namespace
}  // namespace rltsc_sim
