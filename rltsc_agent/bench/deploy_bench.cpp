// rltsc_deploy_bench: how fast a deployed pixel policy answers its camera.
// Publishes rendered 84x84 frames on `image` to a running rltsc_policy_node
// (~trigger frame) and times image publish -> command arrival:
//   1. latency: one frame at a time, each after the previous command came
//      (median, p99, max over ~frames);
//   2. rates: ~rate_frames frames at each rate of ~rates (Hz), open loop:
//      the share answered and the p99 latency; a rate is held when >= 99%
//      of its frames are answered within one period;
//   3. baseline, same run: the same checkpoint's DeployedPolicy::act in this
//      process (no ROS), and the ratio of the ROS latency to it.
// Parameters: ~checkpoint (for the baseline), ~frames (2000), ~rate_frames
// (300), ~rates ("25 50 100 200 400"), ~task (cartpole_swingup), ~transport
// (raw: sensor_msgs/Image on `image`; jpeg or png: CompressedImage on
// `image/compressed`, encoded beforehand as a camera driver does, so the
// latency holds transport, decoding and the policy).
// Run it with launch/deploy_bench.launch.

#include <ros/ros.h>
#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>
#include <std_msgs/Float64MultiArray.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <mutex>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <thread>

#include "rltsc_agent/deployment.h"
#include "rltsc_sim/ros_conversions.h"
#include "rltsc_sim/statistics.h"

namespace {

using rltsc_sim::percentile;
using Clock = std::chrono::steady_clock;

// Frames of a random cartpole episode, as the camera would send them.
std::vector<rltsc_sim::Image> rendered_frames(const std::string& task, int count) {
  rltsc_sim::EnvironmentConfig config;
  config.task = task;
  rltsc_sim::Environment env(config);
  std::vector<rltsc_sim::Image> frames{env.reset(0).frame};
  rltsc_sim::Random random(1);
  while (static_cast<int>(frames.size()) < count) {
    std::vector<double> action(env.spec().action_dim);
    for (double& a : action) a = random.uniform(-1.0, 1.0);
    const rltsc_sim::TimeStep step = env.step(action);
    frames.push_back(step.frame);
    if (step.last()) frames.push_back(env.reset().frame);
  }
  return frames;
}

// What a camera driver of `format` (jpeg, png) publishes for each frame.
std::vector<sensor_msgs::CompressedImage> compressed_frames(const std::vector<rltsc_sim::Image>& frames,
                                                            const std::string& format) {
  std::vector<sensor_msgs::CompressedImage> out;
  for (const rltsc_sim::Image& frame : frames) {
    cv::Mat rgb(frame.height, frame.width, CV_8UC3, const_cast<std::uint8_t*>(frame.rgb.data())), bgr;
    cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
    sensor_msgs::CompressedImage msg;
    msg.format = "rgb8; " + format + " compressed bgr8";
    cv::imencode(format == "jpeg" ? ".jpg" : ".png", bgr, msg.data);
    out.push_back(std::move(msg));
  }
  return out;
}

class Bench {
 public:
  Bench(ros::NodeHandle& node, const std::string& transport, const std::vector<rltsc_sim::Image>& frames) {
    if (transport != "raw" && transport != "jpeg" && transport != "png")
      throw std::invalid_argument("~transport '" + transport + "' is not raw, jpeg or png");
    if (transport == "raw") {
      image_pub_ = node.advertise<sensor_msgs::Image>("image", 1000);
    } else {
      compressed_ = compressed_frames(frames, transport);
      image_pub_ = node.advertise<sensor_msgs::CompressedImage>("image/compressed", 1000);
    }
    command_sub_ =
        node.subscribe("command", 1000, &Bench::on_command, this, ros::TransportHints().tcpNoDelay());
  }

  bool wait_for_policy(double timeout_s) {
    const ros::WallTime end = ros::WallTime::now() + ros::WallDuration(timeout_s);
    while (ros::ok() && ros::WallTime::now() < end) {
      if (image_pub_.getNumSubscribers() > 0 && command_sub_.getNumPublishers() > 0) return true;
      ros::WallDuration(0.05).sleep();
    }
    return false;
  }

  // Sends frame `id` and returns when it was sent.
  Clock::time_point send(const rltsc_sim::Image& frame, std::uint32_t id, std::size_t index) {
    if (!compressed_.empty()) {
      sensor_msgs::CompressedImage msg = compressed_[index % compressed_.size()];
      msg.header.stamp = ros::Time::now();
      msg.header.seq = id;
      const Clock::time_point sent = Clock::now();
      image_pub_.publish(msg);
      return sent;
    }
    sensor_msgs::Image msg = rltsc_sim::to_image_msg(frame, ros::Time::now(), "camera");
    msg.header.seq = id;
    const Clock::time_point sent = Clock::now();
    image_pub_.publish(msg);
    return sent;
  }

  long answered() const { return answered_; }
  Clock::time_point last_answer() {
    std::lock_guard<std::mutex> lock(mutex_);
    return last_answer_;
  }
  std::vector<Clock::time_point> answers_since(std::size_t first) {
    std::lock_guard<std::mutex> lock(mutex_);
    return std::vector<Clock::time_point>(answer_times_.begin() + std::min(first, answer_times_.size()),
                                          answer_times_.end());
  }

 private:
  void on_command(const std_msgs::Float64MultiArray&) {
    std::lock_guard<std::mutex> lock(mutex_);
    last_answer_ = Clock::now();
    answer_times_.push_back(last_answer_);
    ++answered_;
  }

  ros::Publisher image_pub_;
  std::vector<sensor_msgs::CompressedImage> compressed_;  ///< per frame, when the transport is compressed
  ros::Subscriber command_sub_;
  std::mutex mutex_;
  std::atomic<long> answered_{0};
  Clock::time_point last_answer_;
  std::vector<Clock::time_point> answer_times_;
};

double ms_between(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "deploy_bench");
  ros::NodeHandle node, params("~");
  ros::AsyncSpinner spinner(1);
  spinner.start();
  const int frames = params.param("frames", 2000);
  const int rate_frames = params.param("rate_frames", 300);
  const std::string task = params.param<std::string>("task", "cartpole_swingup");
  std::vector<double> rates;
  {
    std::istringstream words(params.param<std::string>("rates", "25 50 100 200 400"));
    for (double r; words >> r;) rates.push_back(r);
  }
  try {
    const std::vector<rltsc_sim::Image> images = rendered_frames(task, 64);
    const std::string transport = params.param<std::string>("transport", "raw");
    Bench bench(node, transport, images);
    if (!bench.wait_for_policy(60))
      throw std::runtime_error("no rltsc_policy_node on 'image' -> 'command' within 60 s");
    ros::WallDuration(1.0).sleep();  // connections settle

    // 1. Latency, one frame in flight.
    std::vector<double> latency;
    for (int i = 0; i < frames && ros::ok(); ++i) {
      const long before = bench.answered();
      const Clock::time_point sent = bench.send(images[i % images.size()], i, i % images.size());
      while (bench.answered() == before && ros::ok() && ms_between(sent, Clock::now()) < 2000)
        std::this_thread::sleep_for(std::chrono::microseconds(20));
      if (bench.answered() == before) throw std::runtime_error("no command for frame " + std::to_string(i));
      latency.push_back(ms_between(sent, bench.last_answer()));
    }
    std::printf(
        "deploy latency (image publish -> command), %s 84x84 %s, %zu frames: median %.2f ms, p99 %.2f ms, "
        "max "
        "%.2f ms\n",
        task.c_str(), transport.c_str(), latency.size(), percentile(latency, 0.5), percentile(latency, 0.99),
        *std::max_element(latency.begin(), latency.end()));

    // 2. Open-loop rates.
    double held = 0;
    for (double rate : rates) {
      const std::size_t first = static_cast<std::size_t>(bench.answered());
      std::vector<Clock::time_point> sent;
      ros::WallRate pace(rate);
      for (int i = 0; i < rate_frames && ros::ok(); ++i) {
        sent.push_back(bench.send(images[i % images.size()], i, i % images.size()));
        pace.sleep();
      }
      ros::WallDuration(0.5).sleep();
      const std::vector<Clock::time_point> answers = bench.answers_since(first);
      // Commands come back in order; a missing one shifts the pairing, so
      // pair k-th answer with k-th frame only while counts agree.
      std::vector<double> lat;
      for (std::size_t k = 0; k < std::min(answers.size(), sent.size()); ++k)
        lat.push_back(ms_between(sent[k], answers[k]));
      const double share = static_cast<double>(answers.size()) / sent.size();
      const double p99 = percentile(lat, 0.99);
      const bool ok = share >= 0.99 && p99 <= 1000.0 / rate;
      if (ok) held = std::max(held, rate);
      std::printf("  %6.1f Hz: %5.1f%% answered, p99 %.2f ms (period %.2f ms) %s\n", rate, 100 * share, p99,
                  1000.0 / rate, ok ? "held" : "not held");
    }
    std::printf("highest control rate held: %.1f Hz\n", held);

    // 3. Baseline: the policy in this process.
    const std::string checkpoint = params.param<std::string>("checkpoint", "");
    if (!checkpoint.empty()) {
      rltsc_agent::DeployedPolicy policy(rltsc_agent::checkpoint_run(checkpoint, {"threads=1"}), {});
      std::vector<double> inference;
      for (int i = 0; i < std::min(frames, 500); ++i) {
        policy.observe_frame(images[i % images.size()], i);
        const Clock::time_point start = Clock::now();
        policy.act(i);
        inference.push_back(ms_between(start, Clock::now()));
      }
      const double base = percentile(inference, 0.5);
      std::printf(
          "baseline, same run: DeployedPolicy::act in-process median %.2f ms, p99 %.2f ms; "
          "ROS path / in-process (medians) = %.2f\n",
          base, percentile(inference, 0.99), percentile(latency, 0.5) / base);
    }
  } catch (const std::exception& error) {
    std::fprintf(stderr, "rltsc_deploy_bench: %s\n", error.what());
    return 1;
  }
  return 0;
}
