# Image of the guidance workspace, built by the very same `make setup` that CI runs
# (ros2_ws/bootstrap.sh: pinned PyPI wheels into /ws/.venv, then colcon build).
# Build from the repo root:  docker build -f docker/Dockerfile -t homotopy-guidance .
FROM python:3.11-slim-bookworm

# The toolchain the bootstrap expects on a fresh machine: gcc/g++, cmake, make, git.
RUN apt-get update \
    && apt-get install -y --no-install-recommends gcc g++ cmake make git \
    && rm -rf /var/lib/apt/lists/*

WORKDIR /ws
COPY . /ws
# A build context may carry a host's venv or colcon output: never reuse them.
RUN rm -rf .venv ros2_ws/build ros2_ws/install ros2_ws/log build \
    && make setup

# Every process runs inside the activated workspace (venv + colcon overlay + ROS env).
ENV ROS_DOMAIN_ID=42
ENTRYPOINT ["bash", "-c", "source /ws/ros2_ws/activate && exec \"$@\"", "--"]
CMD ["homotopy_guidance_node"]
