// Wiring of rltsc_sim_node, checked from a separate client node.

#include <gtest/gtest.h>
#include <ros/ros.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_listener.h>

#include <cmath>

#include "rltsc_msgs/GetSpec.h"
#include "rltsc_msgs/LoadTask.h"
#include "rltsc_msgs/Reset.h"
#include "rltsc_msgs/Step.h"
#include "rltsc_sim/task_file.h"

namespace {

const ros::Duration kWait(10.0);

template <typename Service>
Service call(const std::string& name, Service srv = Service()) {
  EXPECT_TRUE(ros::service::waitForService(name, kWait)) << name;
  EXPECT_TRUE(ros::service::call(name, srv)) << name;
  return srv;
}

rltsc_msgs::Step step_with(std::vector<double> action) {
  rltsc_msgs::Step srv;
  srv.request.action = std::move(action);
  return call("sim/step", srv);
}

rltsc_msgs::Reset reset_with(std::int64_t seed) {
  rltsc_msgs::Reset srv;
  srv.request.seed = seed;
  return call("sim/reset", srv);
}

TEST(SimNode, ResetThenStepReturnFreshObservations) {
  const auto reset = reset_with(3);
  ASSERT_TRUE(reset.response.success) << reset.response.message;
  EXPECT_EQ(reset.response.image.width, 84u);
  EXPECT_EQ(reset.response.image.encoding, "rgb8");
  EXPECT_EQ(reset.response.state.size(), 5u);
  const auto step = step_with({1.0});
  ASSERT_TRUE(step.response.success) << step.response.message;
  EXPECT_EQ(step.response.step_index, 1);
  EXPECT_EQ(step.response.episode_id, reset.response.episode_id);
  EXPECT_EQ(step.response.step_type, rltsc_msgs::Step::Response::MID);
  EXPECT_FALSE(step.response.episode_end);
  // Action repeat 8 at 10 ms: the reply is 80 ms of sim time later.
  EXPECT_NEAR((step.response.sim_time - reset.response.sim_time).toSec(), 0.08, 1e-6);
  EXPECT_NE(step.response.state, reset.response.state);
  EXPECT_NE(step.response.image.data, reset.response.image.data);
}

TEST(SimNode, SameSeedSameEpisode) {
  const auto a = reset_with(11);
  const auto a_step = step_with({0.5});
  const auto b = reset_with(11);
  const auto b_step = step_with({0.5});
  EXPECT_EQ(a.response.state, b.response.state);
  EXPECT_EQ(a_step.response.state, b_step.response.state);
  EXPECT_EQ(a_step.response.image.data, b_step.response.image.data);
  EXPECT_EQ(a_step.response.reward, b_step.response.reward);
}

TEST(SimNode, EpisodeEndsAfter125Steps) {
  reset_with(0);
  rltsc_msgs::Step step;
  int count = 0;
  do {
    step = step_with({0.0});
    ++count;
  } while (step.response.success && !step.response.episode_end && count < 200);
  EXPECT_EQ(count, 125);
  EXPECT_EQ(step.response.step_type, rltsc_msgs::Step::Response::LAST);
  EXPECT_EQ(step.response.discount, 1.0);
  const auto after = step_with({0.0});
  EXPECT_FALSE(after.response.success);
  EXPECT_NE(after.response.message.find("reset"), std::string::npos) << after.response.message;
}

TEST(SimNode, BadActionsAreRejectedAndTheNodeKeepsServing) {
  reset_with(1);
  const auto wrong_length = step_with({0.1, 0.2, 0.3});
  EXPECT_FALSE(wrong_length.response.success);
  EXPECT_NE(wrong_length.response.message.find("expects 1"), std::string::npos)
      << wrong_length.response.message;
  const auto nan = step_with({std::nan("")});
  EXPECT_FALSE(nan.response.success);
  EXPECT_NE(nan.response.message.find("NaN"), std::string::npos) << nan.response.message;
  const auto inf = step_with({INFINITY});
  EXPECT_FALSE(inf.response.success);
  const auto fine = step_with({0.0});
  EXPECT_TRUE(fine.response.success);
  EXPECT_EQ(fine.response.step_index, 1);  // the rejected actions did not step
}

TEST(SimNode, ImageAndCameraInfoShareStampAndFrame) {
  ros::NodeHandle node;
  sensor_msgs::ImageConstPtr image;
  sensor_msgs::CameraInfoConstPtr info;
  auto image_sub = node.subscribe<sensor_msgs::Image>(
      "sim/camera/image_raw", 10, [&](const sensor_msgs::ImageConstPtr& m) { image = m; });
  auto info_sub = node.subscribe<sensor_msgs::CameraInfo>(
      "sim/camera/camera_info", 10, [&](const sensor_msgs::CameraInfoConstPtr& m) { info = m; });
  const ros::WallTime deadline = ros::WallTime::now() + ros::WallDuration(10.0);
  while (image_sub.getNumPublishers() == 0 && ros::WallTime::now() < deadline)
    ros::WallDuration(0.05).sleep();
  ros::WallDuration(0.3).sleep();  // let the publisher see our subscription
  reset_with(2);
  const auto step = step_with({0.3});
  // The two topics arrive independently: wait for both of this step's.
  auto arrived = [&] {
    return image && info && image->header.stamp == step.response.sim_time &&
           info->header.stamp == step.response.sim_time;
  };
  while (!arrived() && ros::WallTime::now() < deadline) {
    ros::spinOnce();
    ros::WallDuration(0.01).sleep();
  }
  ASSERT_TRUE(image && info);
  EXPECT_EQ(image->header.stamp, step.response.sim_time);
  EXPECT_EQ(info->header.stamp, image->header.stamp);
  EXPECT_EQ(info->header.frame_id, image->header.frame_id);
  EXPECT_EQ(image->header.frame_id, "fixed_camera_optical_frame");
  EXPECT_EQ(image->data, step.response.image.data);
  EXPECT_GT(info->K[0], 0.0);
}

TEST(SimNode, TfFramesExist) {
  tf2_ros::Buffer buffer;
  tf2_ros::TransformListener listener(buffer);
  for (int i = 0; i < 5; ++i) {
    step_with({0.0});
    ros::WallDuration(0.1).sleep();
  }
  std::string error;
  for (const char* frame :
       {"cart", "pole_1", "fixed_camera_link", "fixed_camera_optical_frame", "base_link"}) {
    EXPECT_TRUE(buffer.canTransform("world", frame, ros::Time(0), ros::Duration(5.0), &error))
        << frame << ": " << error;
  }
}

TEST(SimNode, SpecAndLoadTask) {
  const auto spec = call<rltsc_msgs::GetSpec>("sim/get_spec");
  ASSERT_TRUE(spec.response.success);
  EXPECT_EQ(spec.response.spec.task, "cartpole_swingup");
  EXPECT_EQ(spec.response.spec.action_dim, 1);
  EXPECT_EQ(spec.response.spec.episode_agent_steps, 125);

  rltsc_msgs::LoadTask unknown;
  unknown.request.task = "acrobot_swingup";
  unknown = call("sim/load_task", unknown);
  EXPECT_FALSE(unknown.response.success);
  EXPECT_NE(unknown.response.message.find("acrobot_swingup"), std::string::npos);
  EXPECT_NE(unknown.response.message.find("still serving cartpole_swingup"), std::string::npos)
      << unknown.response.message;

  rltsc_msgs::LoadTask broken;
  broken.request.task = "cartpole_swingup";
  broken.request.mjcf_path = "/nonexistent/model.xml";
  broken = call("sim/load_task", broken);
  EXPECT_FALSE(broken.response.success);
  EXPECT_NE(broken.response.message.find("/nonexistent/model.xml"), std::string::npos);
  EXPECT_TRUE(step_with({0.0}).response.success);  // the old task still steps

  rltsc_msgs::LoadTask finger;
  finger.request.task = "finger_spin";
  finger = call("sim/load_task", finger);
  ASSERT_TRUE(finger.response.success) << finger.response.message;
  EXPECT_EQ(finger.response.spec.action_dim, 2);
  EXPECT_TRUE(step_with({0.1, 0.1}).response.success);

  rltsc_msgs::LoadTask back;
  back.request.task = "cartpole_swingup";
  EXPECT_TRUE(call("sim/load_task", back).response.success);
}

TEST(SimNode, ATaskFileSentWholeLoadsWhereItsFilesAreNot) {
  // As the agent sends it to a simulator on another host: the YAML and the
  // compiled model; the path only labels it, and the file's own model line
  // names nothing on this host.
  const std::string path = std::string(RLTSC_SOURCE_DIR) + "/config/task_files/arm_reach.yaml";
  const rltsc_sim::TaskInfo info = rltsc_sim::load_task_file(path);
  std::string text = info.file_text;
  const std::string model_line = "model: package://rltsc_sim/mjcf/arm.xml";
  ASSERT_NE(text.find(model_line), std::string::npos);
  text.replace(text.find(model_line), model_line.size(), "model: not_on_this_host.xml");
  rltsc_msgs::LoadTask load;
  load.request.task = "/elsewhere/robots/arm_reach.yaml";
  load.request.task_file_text = text;
  load.request.model_mjb = rltsc_sim::compiled_model(info);
  load = call("sim/load_task", load);
  ASSERT_TRUE(load.response.success) << load.response.message;
  EXPECT_EQ(load.response.spec.task, "arm_reach");
  EXPECT_EQ(load.response.spec.action_dim, 3);
  EXPECT_EQ(load.response.spec.episode_agent_steps, 63);
  EXPECT_TRUE(step_with({0.1, 0.2, -0.3}).response.success);

  // Without the model, the file's model line must name a file here: it does not.
  rltsc_msgs::LoadTask no_model = load;
  no_model.request.model_mjb.clear();
  no_model = call("sim/load_task", no_model);
  EXPECT_FALSE(no_model.response.success);
  EXPECT_NE(no_model.response.message.find("key 'model'"), std::string::npos) << no_model.response.message;
  EXPECT_NE(no_model.response.message.find("still serving arm_reach"), std::string::npos)
      << no_model.response.message;

  rltsc_msgs::LoadTask bad = load;
  bad.request.task_file_text = text + "rewrd: 1\n";
  bad = call("sim/load_task", bad);
  EXPECT_FALSE(bad.response.success);
  EXPECT_NE(bad.response.message.find("unknown key 'rewrd'"), std::string::npos) << bad.response.message;
  EXPECT_TRUE(step_with({0.0, 0.0, 0.0}).response.success);  // the arm still steps

  // A name after a file is that name's task, not the file's again.
  rltsc_msgs::LoadTask back;
  back.request.task = "cartpole_swingup";
  back = call("sim/load_task", back);
  EXPECT_TRUE(back.response.success);
  EXPECT_EQ(back.response.spec.task, "cartpole_swingup");
}

// Run by sim_node_bad_task.test: the node was started with an unknown task.
TEST(BadTask, NodeAnswersWithTheLoadError) {
  const auto reset = reset_with(0);
  EXPECT_FALSE(reset.response.success);
  EXPECT_NE(reset.response.message.find("no_such_task"), std::string::npos) << reset.response.message;
  const auto step = step_with({0.0});
  EXPECT_FALSE(step.response.success);
  rltsc_msgs::LoadTask load;
  load.request.task = "reacher_easy";
  load = call("sim/load_task", load);
  ASSERT_TRUE(load.response.success) << load.response.message;
  EXPECT_TRUE(step_with({0.0, 0.0}).response.success);
}

}  // namespace

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "sim_node_client_test");
  ros::NodeHandle node;
  ros::AsyncSpinner spinner(1);  // tf listener callbacks
  spinner.start();
  return RUN_ALL_TESTS();
}
