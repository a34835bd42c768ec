# Source this file for a shell that has hand_orientation's ROS packages, Python messages and
# binaries:   source scripts/env.sh
# (scripts/setup.sh makes what it points at: build/python, target/release, .venv.)
_ho_root="$(cd "$(dirname "${BASH_SOURCE[0]:-$0}")/.." && pwd)"
case ":${ROS_PACKAGE_PATH:-}:" in
    *":${_ho_root}/ros:"*) ;;
    *) export ROS_PACKAGE_PATH="${_ho_root}/ros:${_ho_root}/msg${ROS_PACKAGE_PATH:+:${ROS_PACKAGE_PATH}}" ;;
esac
case ":${PYTHONPATH:-}:" in
    *":${_ho_root}/build/python:"*) ;;
    *) export PYTHONPATH="${_ho_root}/build/python${PYTHONPATH:+:${PYTHONPATH}}" ;;
esac
case ":${PATH}:" in
    *":${_ho_root}/target/release:"*) ;;
    *) export PATH="${_ho_root}/target/release:${_ho_root}/.venv/bin:${PATH}" ;;
esac
export ROS_MASTER_URI="${ROS_MASTER_URI:-http://localhost:11311}"
unset _ho_root
