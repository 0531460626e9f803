#!/usr/bin/env bash
# One-command setup on Debian 12 (as root): apt packages, .venv, catkin build, env.sh.
# Idempotent: each stage is skipped when its inputs have not changed (stamps in .stamps/).
set -euo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
cd "$repo"
mkdir -p .stamps

APT_PACKAGES=(
  python3-rospy python3-roslaunch python3-rostest python3-rosgraph python3-rosnode python3-rosservice
  python3-rostopic python3-rosmaster python3-rosparam python3-rosmsg python3-tf2-ros python3-tf2-geometry-msgs
  python3-actionlib python3-actionlib-msgs python3-catkin-pkg catkin ros-message-generation ros-message-runtime
  ros-std-msgs ros-std-srvs ros-geometry-msgs ros-sensor-msgs ros-trajectory-msgs ros-visualization-msgs
  ros-nav-msgs ros-rosgraph-msgs ros-tf2-msgs ros-actionlib-msgs ros-robot-state-publisher rosout rosbash
  libroscpp-dev libstd-msgs-dev libgeometry-msgs-dev libtrajectory-msgs-dev libactionlib-msgs-dev python3-rostest
  python3-pyode python3-pykdl python3-numpy python3-scipy python3-yaml python3-venv python3-dev
  python3-std-msgs python3-geometry-msgs python3-trajectory-msgs python3-sensor-msgs python3-nav-msgs
  python3-visualization-msgs python3-rosgraph-msgs python3-tf2-msgs python3-std-srvs
  rviz xvfb imagemagick make cmake g++
)

stamp_ok() { [ -f ".stamps/$1" ] && [ "$(cat ".stamps/$1")" = "$2" ]; }

apt_key=$(echo "${APT_PACKAGES[*]}" | sha1sum | cut -c1-16)
if ! stamp_ok apt "$apt_key" || ! dpkg -s "${APT_PACKAGES[@]}" >/dev/null 2>&1; then
  echo "setup: installing Debian packages (ROS 1, ODE, KDL, rviz, Xvfb) ..."
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${APT_PACKAGES[@]}" >/dev/null
  echo "$apt_key" > .stamps/apt
fi

pip_key=$(sha1sum requirements.txt | cut -c1-16)
if [ ! -x .venv/bin/python ] || ! stamp_ok pip "$pip_key"; then
  echo "setup: creating .venv (system site packages) and installing requirements.txt ..."
  [ -x .venv/bin/python ] || /usr/bin/python3 -m venv --system-site-packages .venv
  .venv/bin/pip install -q --disable-pip-version-check -r requirements.txt
  echo "$pip_key" > .stamps/pip
fi

# PYTHON_EXECUTABLE is the venv (over /usr/bin/python3, so catkin_pkg is seen): relays then run in it.
# The catkin workspace lives outside the repo: a workspace inside the package it links to makes a
# directory loop that rosrun's executable search follows.
ws=${PR2_ASSEMBLY_WS:-${XDG_CACHE_HOME:-$HOME/.cache}/pr2_assembly/ws-$(echo "$repo" | sha1sum | cut -c1-10)}
build_key=$(echo "$ws" | cat - tools/setup.sh CMakeLists.txt package.xml setup.py msg/*.msg srv/*.srv action/*.action | sha1sum | cut -c1-16)
if [ ! -f "$ws/devel/setup.bash" ] || ! stamp_ok catkin "$build_key"; then
  echo "setup: catkin_make (message generation) ..."
  mkdir -p "$ws/src"
  ln -sfn "$repo" "$ws/src/pr2_assembly"
  (cd "$ws" && catkin_make -DPYTHON_EXECUTABLE="$repo/.venv/bin/python" -DCATKIN_ENABLE_TESTING=OFF \
    > "$repo/.stamps/catkin.log" 2>&1) || { tail -30 .stamps/catkin.log; exit 1; }
  echo "$build_key" > .stamps/catkin
fi

# numba compiles the IK kernels on first use and caches them in src/.../robot/__pycache__; do it
# here once (~15 s) so a node's or a test's first IK query does not. numba keys its cache on the
# files' mtimes, so this stamp does too.
kernels=(src/pr2_assembly/robot/ik_closed_form.py src/pr2_assembly/robot/ik_search.py src/pr2_assembly/robot/fk_kernel.py)
kernel_key=$(stat -c '%n %Y %s' "${kernels[@]}" requirements.txt | sha1sum | cut -c1-16)
if ! stamp_ok kernels "$kernel_key"; then
  echo "setup: compiling the IK kernels (numba, cached) ..."
  PYTHONPATH="$repo/src" .venv/bin/python -c 'from pr2_assembly.robot.kinematics import ArmKinematics as A; A("right").link_poses(A("right").mid)'
  echo "$kernel_key" > .stamps/kernels
fi

# FurnitureBench's meshes and assembled poses (pinned wheel, sha256-checked; stamped).
bash tools/fetch_furniture_bench.sh

cat > env.sh.tmp <<ENV
# Written by tools/setup.sh: source it for rosrun/roslaunch/rostest with the venv and messages.
source "$ws/devel/setup.bash"
export VIRTUAL_ENV="$repo/.venv"
export PATH="$repo/.venv/bin:\$PATH"
export ROS_HOME="\${ROS_HOME:-$repo/.ros}"
export ROSCONSOLE_STDOUT_LINE_BUFFERED=1
ENV
mv env.sh.tmp env.sh
echo "setup: ready (source env.sh)"
