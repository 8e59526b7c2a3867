# rail-abs image: the same scripts/setup.sh as a developer machine and CI, no second recipe.
# Build from the repository root:  docker build -f docker/Dockerfile -t rail-abs .
FROM python:3.11-slim-bookworm

RUN apt-get update \
 && apt-get install -y --no-install-recommends cmake g++ gcc make \
 && rm -rf /var/lib/apt/lists/*

WORKDIR /rail-abs
COPY requirements.lock requirements.in pyproject.toml env.sh ./
COPY scripts ./scripts
COPY ros2_ws/src ./ros2_ws/src
RUN bash scripts/setup.sh

COPY docker/entrypoint.sh /usr/local/bin/rail-abs-entrypoint
ENV ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET
ENTRYPOINT ["/usr/local/bin/rail-abs-entrypoint"]
CMD ["bash"]
