cmake_minimum_required(VERSION 3.8)
project(feel_msgs)

# Build in a ROS 2 workspace (colcon build --packages-select feel_msgs), then
# `ros2 bag play` can publish the /feel/contact and /feel/decision messages
# of feel's recordings and `ros2 topic echo` shows them.

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/Contact.msg"
  "msg/Decision.msg"
  DEPENDENCIES std_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
