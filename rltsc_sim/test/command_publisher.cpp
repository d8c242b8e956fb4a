// Test helper: publishes a constant action on a command topic at a fixed rate.

#include <ros/ros.h>
#include <std_msgs/Float64MultiArray.h>

int main(int argc, char** argv) {
  ros::init(argc, argv, "command_publisher");
  ros::NodeHandle node, params("~");
  double rate = 20.0;
  std::vector<double> action{0.5};
  params.param("rate", rate, rate);
  params.param("action", action, action);
  ros::Publisher pub = node.advertise<std_msgs::Float64MultiArray>("command", 1);
  std_msgs::Float64MultiArray command;
  command.data = action;
  ros::Rate loop(rate);
  while (ros::ok()) {
    pub.publish(command);
    loop.sleep();
  }
  return 0;
}
