#pragma once

// ROS 1 message deserialization that checks every array length against
// the bytes left before allocating. roscpp's own IStream resizes a vector
// to the length a message claims and only then finds the bytes missing:
// a 30-byte service request claiming a 4 GB uint8[] makes a node allocate
// and zero 4 GB (found by fuzz/targets/fuzz_sim_requests.cpp). This stream
// runs the generated Serializer<M>::read of any message type, so the
// checks hold for every field of every message, nested ones included.

#include <ros/node_handle.h>
#include <ros/serialization.h>
#include <ros/service_callback_helper.h>
#include <ros/subscription_callback_helper.h>
#include <ros/time.h>

#include <boost/array.hpp>
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

namespace rltsc_sim {

class BoundedIStream {
 public:
  BoundedIStream(const std::uint8_t* data, std::size_t size) : at_(data), left_(size) {}

  /// What the generated serializers call for each field.
  template <typename T>
  void next(T& value) {
    read(value);
  }

 private:
  template <typename T>
  std::enable_if_t<std::is_arithmetic_v<T>> read(T& value) {
    std::memcpy(&value, take(sizeof(T)), sizeof(T));
  }
  void read(std::string& text) {
    const std::uint32_t length = read_length(1);
    const std::uint8_t* bytes = take(length);
    text.assign(reinterpret_cast<const char*>(bytes), length);
  }
  void read(ros::Time& time) {
    read(time.sec);
    read(time.nsec);
  }
  void read(ros::Duration& duration) {
    read(duration.sec);
    read(duration.nsec);
  }
  template <typename T, typename A>
  void read(std::vector<T, A>& values) {
    values.resize(read_length(min_size<T>()));
    if constexpr (std::is_arithmetic_v<T>) {
      const std::size_t bytes = values.size() * sizeof(T);
      if (bytes > 0) std::memcpy(values.data(), take(bytes), bytes);
    } else {
      for (T& value : values) read(value);
    }
  }
  template <typename T, std::size_t N>
  void read(boost::array<T, N>& values) {
    for (T& value : values) read(value);
  }
  template <typename M>
  std::enable_if_t<ros::message_traits::IsMessage<M>::value> read(M& message) {
    ros::serialization::Serializer<M>::read(*this, message);
  }

  // An array's length, refused when its elements (each at least
  // element_bytes long) cannot fit in what is left.
  std::uint32_t read_length(std::size_t element_bytes) {
    std::uint32_t length = 0;
    read(length);
    if (static_cast<std::uint64_t>(length) * element_bytes > left_) {
      throw std::length_error("an array claims " + std::to_string(length) + " elements (" +
                              std::to_string(static_cast<std::uint64_t>(length) * element_bytes) +
                              " bytes or more) but the message has " + std::to_string(left_) + " bytes left");
    }
    return length;
  }
  // The fewest bytes one serialized T takes.
  template <typename T>
  static std::size_t min_size() {
    if constexpr (std::is_arithmetic_v<T>) {
      return sizeof(T);
    } else if constexpr (std::is_same_v<T, std::string>) {
      return 4;
    } else if constexpr (std::is_same_v<T, ros::Time> || std::is_same_v<T, ros::Duration>) {
      return 8;
    } else {
      return std::max<std::size_t>(1, ros::serialization::serializationLength(T()));
    }
  }
  const std::uint8_t* take(std::size_t bytes) {
    if (bytes > left_) {
      throw std::length_error("the message ends " + std::to_string(bytes - left_) + " bytes early");
    }
    const std::uint8_t* start = at_;
    at_ += bytes;
    left_ -= bytes;
    return start;
  }

  const std::uint8_t* at_;
  std::size_t left_;
};

/// Deserializes `message` from exactly `size` bytes; std::length_error
/// naming the problem if an array does not fit or bytes are missing.
template <typename M>
void bounded_deserialize(const std::uint8_t* data, std::size_t size, M& message) {
  BoundedIStream stream(data, size);
  ros::serialization::Serializer<M>::read(stream, message);
}

/// roscpp's service helper with the bounded deserializer: a malformed
/// request never reaches the callback; the client gets the call failed
/// with an error naming the problem (roscpp sends an exception's text). Install it with
/// AdvertiseServiceOptions::helper.
template <typename Service>
class BoundedServiceHelper : public ros::ServiceCallbackHelper {
 public:
  using Request = typename Service::Request;
  using Response = typename Service::Response;
  using Callback = boost::function<bool(Request&, Response&)>;
  explicit BoundedServiceHelper(Callback callback) : callback_(std::move(callback)) {}

  bool call(ros::ServiceCallbackHelperCallParams& params) override {
    Request req;
    Response res;
    const ros::SerializedMessage& m = params.request;
    try {
      bounded_deserialize(m.message_start, m.num_bytes - (m.message_start - m.buf.get()), req);
    } catch (const std::length_error& error) {
      // roscpp answers an exception (not a false return) with its text.
      throw std::length_error(std::string("malformed ") + ros::service_traits::datatype<Service>() +
                              " request: " + error.what());
    }
    const bool ok = callback_(req, res);
    params.response = ros::serialization::serializeServiceResponse(ok, res);
    return ok;
  }

 private:
  Callback callback_;
};

/// node.advertiseService with BoundedServiceHelper.
template <typename Service>
ros::ServiceServer advertise_bounded_service(ros::NodeHandle& node, const std::string& name,
                                             typename BoundedServiceHelper<Service>::Callback callback) {
  ros::AdvertiseServiceOptions options;
  options.init<typename Service::Request, typename Service::Response>(name, callback);
  options.helper = boost::make_shared<BoundedServiceHelper<Service>>(callback);
  return node.advertiseService(options);
}

/// roscpp's subscription helper with the bounded deserializer: roscpp logs
/// the error (with the publisher) and drops the message. P is the
/// callback's parameter, as roscpp takes it (const M&, a MessageEvent, ...).
template <typename P>
class BoundedSubscriptionHelper : public ros::SubscriptionCallbackHelperT<P> {
 public:
  using Message = typename ros::ParameterAdapter<P>::Message;
  using ros::SubscriptionCallbackHelperT<P>::SubscriptionCallbackHelperT;
  ros::VoidConstPtr deserialize(const ros::SubscriptionCallbackHelperDeserializeParams& params) override {
    auto message = boost::make_shared<Message>();
    try {
      bounded_deserialize(params.buffer, params.length, *message);
    } catch (const std::length_error& error) {
      throw std::length_error(std::string("malformed ") + ros::message_traits::datatype<Message>() + ": " +
                              error.what());
    }
    return message;
  }
};

/// node.subscribe with BoundedSubscriptionHelper.
template <typename P>
ros::Subscriber subscribe_bounded(ros::NodeHandle& node, const std::string& topic, std::uint32_t queue_size,
                                  boost::function<void(P)> callback) {
  ros::SubscribeOptions options;
  options.initByFullCallbackType<P>(topic, queue_size, callback);
  options.helper = boost::make_shared<BoundedSubscriptionHelper<P>>(callback);
  return node.subscribe(options);
}

}  // namespace rltsc_sim
