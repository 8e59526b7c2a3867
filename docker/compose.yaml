# The node graph with one service per node, talking DDS across the compose network.
# From the repository root:  mkdir -p runs && docker compose -f docker/compose.yaml up --abort-on-container-exit
# The bag lands in ./runs/compose/bag (remove it before the next run: bags are never overwritten).
# The nodes run as uid 1000 and write into ./runs: where your uid is another, build with
# RAIL_ABS_UID=$(id -u) docker compose -f docker/compose.yaml build
name: rail-abs

x-node: &node
  image: rail-abs:latest
  build:
    context: ..
    dockerfile: docker/Dockerfile
    args:
      RAIL_ABS_UID: ${RAIL_ABS_UID:-1000}
  environment:
    ROS_DOMAIN_ID: "42"
    ROS_AUTOMATIC_DISCOVERY_RANGE: SUBNET
    FASTRTPS_DEFAULT_PROFILES_FILE: /rail-abs/ros2_ws/install/rail_abs_sim/share/rail_abs_sim/config/fastdds.xml
  # ./runs must exist, made by you: were Docker to create it, root would own it, and the nodes,
  # which do not run as root, could not write into it.
  volumes:
    - type: bind
      source: ../runs
      target: /rail-abs/runs
      bind:
        create_host_path: false
  # Healthy once the node's own process has joined ROS domain 42: it has imported everything,
  # started ROS and bound the domain's DDS ports (docker/healthcheck.sh). Checked every second.
  healthcheck:
    test: ["CMD", "/usr/local/bin/rail-abs-healthcheck"]
    interval: 1s
    timeout: 5s
    retries: 3
    start_period: 120s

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

  # The plant steps the run: it starts once the other three are healthy, in the domain, so that
  # it does not spend its start_timeout waiting for their start-up.
  plant:
    <<: *node
    depends_on:
      recorder:
        condition: service_healthy
      controller:
        condition: service_healthy
      driver:
        condition: service_healthy
    command:
      - ros2_ws/install/rail_abs_sim/lib/rail_abs_sim/plant
      - --ros-args
      - -p
      - scenario:=ros2_ws/install/rail_abs_sim/share/rail_abs_sim/scenarios/paper.yaml
      - -p
      - dt:=0.01
      - -p
      - expect_recorder:=true
