# rail-abs image: the same scripts/setup.sh as a developer machine and CI, no second recipe.
# Build from the repository root:  docker build -f docker/Dockerfile -t rail-abs .
# The build context is the repository root; /.dockerignore keeps it to what is copied below.
FROM python:3.11-slim-bookworm

# No pip cache in the image: pip honours this over the PIP_CACHE_DIR that setup.sh sets.
ENV PIP_NO_CACHE_DIR=1

RUN apt-get update \
 && apt-get install -y --no-install-recommends cmake g++ gcc make \
 && rm -rf /var/lib/apt/lists/*

# The nodes run as this user, not as root. Its fixed uid owns the workspace and the run folder;
# give the uid of your own account where it is not 1000, so that a bind-mounted runs/ is writable.
ARG RAIL_ABS_UID=1000
RUN groupadd --gid "$RAIL_ABS_UID" rail-abs \
 && useradd --uid "$RAIL_ABS_UID" --gid rail-abs --create-home --shell /bin/bash rail-abs \
 && mkdir -p /rail-abs/runs /rail-abs/ros2_ws \
 && chown -R rail-abs:rail-abs /rail-abs

WORKDIR /rail-abs
USER rail-abs
COPY --chown=rail-abs:rail-abs requirements.lock requirements.in pyproject.toml env.sh ./
COPY --chown=rail-abs:rail-abs scripts ./scripts
COPY --chown=rail-abs:rail-abs ros2_ws/src ./ros2_ws/src
# The colcon build and log folders and any pip cache are not needed to run: not kept in the layer.
RUN bash scripts/setup.sh \
 && rm -rf .cache ros2_ws/build ros2_ws/log

COPY docker/entrypoint.sh /usr/local/bin/rail-abs-entrypoint
COPY docker/healthcheck.sh /usr/local/bin/rail-abs-healthcheck
ENV ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET
ENTRYPOINT ["/usr/local/bin/rail-abs-entrypoint"]
CMD ["bash"]
