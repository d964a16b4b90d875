# TaSPL-ROS on Debian bookworm with Python 3.11, set up exactly as a fresh
# machine is: `make setup` (pinned requirements.txt into .venv, colcon build).
#
#   docker build -f docker/Dockerfile -t taspl-ros .
#   docker run --rm taspl-ros                        # make demo, headless
#   docker run --rm taspl-ros make test              # the test suite
#   docker run --rm -it -e DISPLAY -v /tmp/.X11-unix:/tmp/.X11-unix taspl-ros bash
#                                                    # GUI: MuJoCo viewer on the host's X server
#
# Note: inside an image pip takes torch==2.13.0 from the package index, whose
# Linux build bundles CUDA (several GB). To get the CPU build, pass your CPU
# index: --build-arg PIP_EXTRA_INDEX_URL=<a CPU index serving torch==2.13.0>.
FROM python:3.11-slim-bookworm

ARG PIP_EXTRA_INDEX_URL=""
ENV PIP_EXTRA_INDEX_URL=${PIP_EXTRA_INDEX_URL} \
    MUJOCO_GL=egl \
    PYTHON=python3.11

# gcc/g++/cmake build taspl_msgs; the GL/X libraries let MuJoCo render headless
# (EGL) or open its viewer on a forwarded X display.
RUN apt-get update \
    && apt-get install -y --no-install-recommends \
       cmake g++ gcc make git libegl1 libgl1 libglib2.0-0 \
       libx11-6 libxcursor1 libxinerama1 libxrandr2 libxi6 \
    && rm -rf /var/lib/apt/lists/*

WORKDIR /taspl
COPY . .
RUN make setup

ENTRYPOINT ["docker/entrypoint.sh"]
CMD ["make", "demo"]
