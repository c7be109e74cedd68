# The guidance node and the bag replay tool, both from the image of docker/Dockerfile.
# Run from the repo root:  docker compose -f docker/compose.yaml up
# Host networking: DDS discovery reaches other ROS 2 processes on this host, in the
# same ROS_DOMAIN_ID. Put the input bag at ./data/input.mcap (next to this file).
x-guidance: &guidance
  image: homotopy-guidance
  build:
    context: ..
    dockerfile: docker/Dockerfile
  network_mode: host
  ipc: host   # Fast DDS shared-memory transport between the containers
  environment:
    ROS_DOMAIN_ID: "${ROS_DOMAIN_ID:-42}"

services:
  guidance:
    <<: *guidance
    command: ["homotopy_guidance_node"]
    restart: unless-stopped

  # The replay spawns its own node on sim time, in a DDS domain and namespace of its own
  # (so it never drives the deployed node above); add --no-spawn to replay into a node
  # that runs with use_sim_time:=true instead.
  replay:
    <<: *guidance
    command: ["homotopy_guidance_replay", "/data/input.mcap", "--out", "/data/out"]
    volumes:
      - ./data:/data
    depends_on:
      - guidance
    restart: "no"
