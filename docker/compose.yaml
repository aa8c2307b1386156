# The two-arm scenario in containers: the PyBullet simulator (robot actions, /clock) and one agent
# per arm, all on one DDS domain (ROS_DOMAIN_ID) on the host network.
#   docker compose -f docker/compose.yaml up --build
# Traces and pictures land in out/compose/ of the checkout.
x-chaski: &chaski
  image: chaski
  network_mode: host
  ipc: host
  environment:
    ROS_DOMAIN_ID: "42"
  volumes:
    - ../out/compose:/out

services:
  sim:
    <<: *chaski
    build:
      context: ..
      dockerfile: docker/Dockerfile
    command: ["ros2", "run", "chaski_sim", "sim", "--plan", "/ws/src/chaski/plans/barrett_two_arm.yaml", "--rate", "1", "--out", "/out"]
  left:
    <<: *chaski
    depends_on: [sim]
    command: ["ros2", "run", "chaski_ros", "agent", "--name", "left", "--plan", "/ws/src/chaski/plans/barrett_two_arm.yaml",
              "--use-sim-time", "--cache-dir", "/out/cache", "--trace", "/out/left.trace.json"]
  right:
    <<: *chaski
    depends_on: [sim]
    command: ["ros2", "run", "chaski_ros", "agent", "--name", "right", "--plan", "/ws/src/chaski/plans/barrett_two_arm.yaml",
              "--use-sim-time", "--cache-dir", "/out/cache", "--trace", "/out/right.trace.json"]
