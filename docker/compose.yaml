# The node graph with one service per node, talking DDS across the compose network.
# From the repository root:  docker compose -f docker/compose.yaml up --abort-on-container-exit
# The bag lands in ./runs/compose/bag (remove it before the next run: bags are never overwritten).
name: rail-abs

x-node: &node
  image: rail-abs:latest
  build:
    context: ..
    dockerfile: docker/Dockerfile
  environment:
    ROS_DOMAIN_ID: "42"
    ROS_AUTOMATIC_DISCOVERY_RANGE: SUBNET
    FASTRTPS_DEFAULT_PROFILES_FILE: /rail-abs/ros2_ws/install/rail_abs_sim/share/rail_abs_sim/config/fastdds.xml
  volumes:
    - ../runs:/rail-abs/runs

services:
  recorder:
    <<: *node
    command:
      - ros2_ws/install/rail_abs_sim/lib/rail_abs_sim/recorder
      - --ros-args
      - -p
      - bag:=runs/compose/bag

  controller:
    <<: *node
    command:
      - ros2_ws/install/rail_abs_controller/lib/rail_abs_controller/bang_bang
      - --ros-args
      - -p
      - expected_subscribers:=2

  driver:
    <<: *node
    command:
      - ros2_ws/install/rail_abs_sim/lib/rail_abs_sim/driver
      - --ros-args
      - -p
      - scenario:=ros2_ws/install/rail_abs_sim/share/rail_abs_sim/scenarios/paper.yaml
      - -p
      - expected_subscribers:=3

  plant:
    <<: *node
    depends_on: [recorder, controller, driver]
    command:
      - ros2_ws/install/rail_abs_sim/lib/rail_abs_sim/plant
      - --ros-args
      - -p
      - scenario:=ros2_ws/install/rail_abs_sim/share/rail_abs_sim/scenarios/paper.yaml
      - -p
      - dt:=0.01
      - -p
      - expect_recorder:=true
