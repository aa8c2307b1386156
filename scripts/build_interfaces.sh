#!/usr/bin/env bash
# Build the chaski_msgs_py interface package (ament_cmake, rosidl) into a venv holding the ROS 2 Jazzy wheels.
# Usage: scripts/build_interfaces.sh VENV [BUILD_DIR]
set -euo pipefail
venv="$(cd "$1" && pwd)"
root="$(cd "$(dirname "$0")/.." && pwd)"
build="${2:-$root/build/chaski_msgs_py}"
mkdir -p "$(dirname "$build")"
"$venv/bin/python" "$root/scripts/fix_rosidl_exports.py" "$venv"
export AMENT_PREFIX_PATH="$venv"
cmake -S "$root/chaski_msgs_py" -B "$build" -DCMAKE_PREFIX_PATH="$venv" -DCMAKE_INSTALL_PREFIX="$venv" \
      -DPython3_EXECUTABLE="$venv/bin/python" -DBUILD_TESTING=OFF -DCMAKE_BUILD_TYPE=Release >"$build.log" 2>&1 \
  || { tail -40 "$build.log"; exit 1; }
cmake --build "$build" -j2 >>"$build.log" 2>&1 || { tail -40 "$build.log"; exit 1; }
cmake --install "$build" >>"$build.log" 2>&1 || { tail -40 "$build.log"; exit 1; }
"$venv/bin/python" -c "from chaski_msgs_py.msg import Claim; from chaski_msgs_py.action import ExecuteActivity" \
  && echo "chaski_msgs_py built and installed into $venv"
