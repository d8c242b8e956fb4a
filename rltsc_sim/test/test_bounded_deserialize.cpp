// The bounded deserializer against roscpp's: the same messages from the
// same bytes, and malformed bytes refused before anything is allocated.

#include <gtest/gtest.h>
#include <rltsc_msgs/EpisodeStart.h>
#include <rltsc_msgs/SetState.h>
#include <rltsc_msgs/Step.h>
#include <std_msgs/Float64MultiArray.h>

#include "rltsc_sim/bounded_deserialize.h"

namespace {

using rltsc_sim::bounded_deserialize;

template <typename M>
std::vector<std::uint8_t> serialized(const M& message) {
  std::vector<std::uint8_t> bytes(ros::serialization::serializationLength(message));
  ros::serialization::OStream stream(bytes.data(), static_cast<std::uint32_t>(bytes.size()));
  ros::serialization::serialize(stream, message);
  return bytes;
}

std::string length_error_of(const std::vector<std::uint8_t>& bytes) {
  rltsc_msgs::SetState::Request req;
  try {
    bounded_deserialize(bytes.data(), bytes.size(), req);
  } catch (const std::length_error& error) {
    return error.what();
  }
  return "";
}

TEST(BoundedDeserialize, ReadsWhatRoscppReads) {
  rltsc_msgs::Step::Request step;
  step.action = {0.25, -1.0, 3.5};
  step.steps = 7;
  rltsc_msgs::Step::Request step_back;
  const auto bytes = serialized(step);
  bounded_deserialize(bytes.data(), bytes.size(), step_back);
  EXPECT_EQ(step_back.action, step.action);
  EXPECT_EQ(step_back.steps, 7);

  // Nested messages, strings, times and arrays of every kind.
  rltsc_msgs::EpisodeStart start;
  start.header.stamp = ros::Time(12, 345);
  start.header.frame_id = "sim1/world";
  start.task = "walker_walk";
  start.state = {1.5, 2.5};
  start.initial_state = {1, 2, 3, 250};
  start.image_width = 84;
  rltsc_msgs::EpisodeStart start_back;
  const auto start_bytes = serialized(start);
  bounded_deserialize(start_bytes.data(), start_bytes.size(), start_back);
  EXPECT_EQ(serialized(start_back), start_bytes);
  EXPECT_EQ(start_back.header.stamp, ros::Time(12, 345));
  EXPECT_EQ(start_back.header.frame_id, "sim1/world");
  EXPECT_EQ(start_back.initial_state, start.initial_state);
}

TEST(BoundedDeserialize, AnArrayLongerThanTheMessageIsRefusedBeforeAllocating) {
  // SetState's uint8[] claiming 4e9 elements in an 8-byte request: roscpp
  // would resize to 4 GB first.
  std::vector<std::uint8_t> bytes = {0x00, 0x28, 0x6b, 0xee, 1, 2, 3, 4};  // 4000000000 little-endian
  const std::string error = length_error_of(bytes);
  EXPECT_NE(error.find("an array claims 4000000000 elements"), std::string::npos) << error;
  EXPECT_NE(error.find("the message has 4 bytes left"), std::string::npos) << error;
  // float64[] counts 8 bytes per element: 1 element in 4 bytes does not fit.
  rltsc_msgs::Step::Request step;
  std::vector<std::uint8_t> one_double = {1, 0, 0, 0, 9, 9, 9, 9};
  EXPECT_THROW(bounded_deserialize(one_double.data(), one_double.size(), step), std::length_error);
}

TEST(BoundedDeserialize, TruncatedMessagesAreRefused) {
  rltsc_msgs::Step::Request step;
  step.action = {0.5, 0.5};
  const auto bytes = serialized(step);
  for (std::size_t cut = 0; cut < bytes.size(); ++cut) {
    rltsc_msgs::Step::Request back;
    EXPECT_THROW(bounded_deserialize(bytes.data(), cut, back), std::length_error) << "cut at " << cut;
  }
  EXPECT_EQ(length_error_of({1, 0}), "the message ends 2 bytes early");
}

TEST(BoundedDeserialize, TheCommandTopicsHelperRefusesAndReadsAsRoscpp) {
  int calls = 0;
  rltsc_sim::BoundedSubscriptionHelper<const std_msgs::Float64MultiArray&> helper(
      [&](const std_msgs::Float64MultiArray&) { ++calls; });
  std_msgs::Float64MultiArray command;
  command.data = {0.5, -0.25};
  auto bytes = serialized(command);
  ros::SubscriptionCallbackHelperDeserializeParams params;
  params.buffer = bytes.data();
  params.length = static_cast<std::uint32_t>(bytes.size());
  const auto message =
      boost::static_pointer_cast<const std_msgs::Float64MultiArray>(helper.deserialize(params));
  EXPECT_EQ(message->data, command.data);
  // The data array's length (after the empty layout: 4 + 4 bytes) claiming 2^31 doubles.
  bytes[8] = 0x00, bytes[9] = 0x00, bytes[10] = 0x00, bytes[11] = 0x80;
  try {
    helper.deserialize(params);
    FAIL() << "accepted";
  } catch (const std::length_error& error) {
    EXPECT_NE(
        std::string(error.what()).find("malformed std_msgs/Float64MultiArray: an array claims 2147483648"),
        std::string::npos)
        << error.what();
  }
  EXPECT_EQ(calls, 0);
}

}  // namespace
