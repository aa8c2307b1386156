# Chaski's typed interfaces: one message per protocol message, the agent status, and the robot action.
cmake_minimum_required(VERSION 3.8)
project(chaski_msgs_py)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(action_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/Claim.msg"
  "msg/Execution.msg"
  "msg/Ready.msg"
  "msg/Heartbeat.msg"
  "msg/LossClaim.msg"
  "msg/AgentStatus.msg"
  "msg/FinishWindow.msg"
  "action/ExecuteActivity.action"
  DEPENDENCIES builtin_interfaces action_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
