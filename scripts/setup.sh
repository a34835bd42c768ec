#!/usr/bin/env bash
# One-time (idempotent) set-up of everything hand_orientation needs on Debian 12, as root.
#
#   bash scripts/setup.sh          # install what is missing; quick when all is there
#
# Steps: Debian packages (libtorch, OpenBLAS, ROS 1, Python), the project venv (.venv, made from
# Debian's /usr/bin/python3 with system site packages so rospy and torch import beside our
# module), the hand mesh asset, the release binaries, and the Python module built into .venv.
# Each step names itself; the first failure stops the script
# with that step's name.
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
step="start"
trap 'echo "setup.sh: FAILED at step: ${step}" >&2' ERR

say() { step="$1"; echo "==> ${step}"; }

# ---------------------------------------------------------------------------------------------
say "debian packages"
packages=(
    # libtorch for tch 0.10.3, and the BLAS it must not run without (4.5 → 173 GFLOP/s)
    libtorch-dev libopenblas0-pthread
    # ROS 1 from Debian: master, client libraries, bags, tf, messages, tools, viewer
    ros-core-dev python3-rospy python3-rosbag python3-roslz4 python3-tf2-ros ros-tf2-msgs
    ros-sensor-msgs ros-geometry-msgs ros-visualization-msgs ros-std-msgs rosbash
    python3-genpy python3-genmsg python3-sensor-msgs python3-visualization-msgs catkin rviz
    # Python side: venv, numpy, torch (for the Python reference benchmark), headless X
    python3-venv python3-numpy python3-torch xvfb
    # the font report plots are labelled with
    fonts-dejavu-core
    # build tools
    build-essential pkg-config clang
)
missing=()
for p in "${packages[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
    echo "installing: ${missing[*]}"
    if [[ $(id -u) -ne 0 ]]; then
        echo "setup.sh: not root; run: sudo apt-get install ${missing[*]}" >&2
        false
    fi
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -q
    apt-get install -y -q --no-install-recommends "${missing[@]}"
else
    echo "all ${#packages[@]} packages present"
fi

# ---------------------------------------------------------------------------------------------
say "python venv (.venv)"
venv="${root}/.venv"
if [[ ! -x "${venv}/bin/python" ]]; then
    /usr/bin/python3 -m venv --system-site-packages "${venv}"
fi
if ! "${venv}/bin/python" -c "import maturin, pytest" 2>/dev/null \
    && ! { [[ -x "${venv}/bin/maturin" ]] && "${venv}/bin/python" -c "import pytest" 2>/dev/null; }; then
    "${venv}/bin/pip" install -q "maturin>=1.5,<2" "pytest>=7"
fi
"${venv}/bin/python" -c "import rospy, rosbag, tf2_ros, numpy, torch" \
    || { echo "the venv cannot import rospy/rosbag/tf2_ros/numpy/torch" >&2; false; }

# ---------------------------------------------------------------------------------------------
say "hand mesh asset"
# Vendored (see hand_mesh/assets/PROVENANCE.md): the npm tarball it comes from is 93 MB.
mesh="${root}/hand_mesh/assets/left.glb"
mesh_sha256="bc67783144944ea1cda54d9247885825ea5fb9d4651469fe7d00be517a5c2b87"
echo "${mesh_sha256}  ${mesh}" | sha256sum --check --quiet \
    || { echo "hand mesh ${mesh} is missing or not the vendored file" >&2; false; }
echo "hand mesh ok (${mesh#"${root}/"})"

# ---------------------------------------------------------------------------------------------
say "rust toolchain"
command -v cargo >/dev/null || { echo "cargo not found (rustup toolchain expected)" >&2; false; }
if ! cargo clippy --version >/dev/null 2>&1; then
    rustup component add clippy
fi

# ---------------------------------------------------------------------------------------------
say "python ros messages (genpy)"
# hand_orientation_msgs for rospy, rostopic and rosbag, without a catkin build: Debian's genpy
# generates them into build/python, which the venv (.pth) and scripts/env.sh put on the path.
msgs_src="${root}/msg/hand_orientation_msgs/msg"
msgs_out="${root}/build/python/hand_orientation_msgs"
if [[ ! -f "${msgs_out}/msg/__init__.py" ]] || [[ -n "$(find "${msgs_src}" -newer "${msgs_out}/msg/__init__.py")" ]]; then
    rm -rf "${msgs_out}"
    mkdir -p "${msgs_out}/msg"
    for m in "${msgs_src}"/*.msg; do
        /usr/bin/python3 /usr/lib/genpy/genmsg_py.py -p hand_orientation_msgs \
            -Ihand_orientation_msgs:"${msgs_src}" -Istd_msgs:/usr/share/std_msgs/msg \
            -Igeometry_msgs:/usr/share/geometry_msgs/msg -o "${msgs_out}/msg" "${m}"
    done
    /usr/bin/python3 /usr/lib/genpy/genmsg_py.py --initpy -p hand_orientation_msgs -o "${msgs_out}/msg"
    touch "${msgs_out}/__init__.py"
fi
site="$("${venv}/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')"
echo "${root}/build/python" > "${site}/hand_orientation_msgs.pth"
"${venv}/bin/python" -c "from hand_orientation_msgs.msg import HandOrientationArray" \
    || { echo "generated messages do not import" >&2; false; }
echo "hand_orientation_msgs for Python in ${msgs_out#"${root}/"}"

# ---------------------------------------------------------------------------------------------
say "build (release): hand_orientation, hand_orientation_node, hand_orientation_sim"
(cd "${root}" && cargo build --quiet --release -p hand_orientation_cli -p ros_bridge -p ros_sim --bins)

# ---------------------------------------------------------------------------------------------
say "python module (hand_orientation, maturin develop --release into .venv)"
# rebuilt when a source it is made of is newer than the last build; `import hand_orientation`
# then works in .venv after this script alone
stamp="${venv}/.hand_orientation_built"
if [[ ! -f "${stamp}" ]] || ! "${venv}/bin/python" -c "import hand_orientation" 2>/dev/null \
    || [[ -n "$(find "${root}/py_ext" "${root}/estimator_core" "${root}/hand_mesh" "${root}/synth" "${root}/Cargo.lock" \
        -newer "${stamp}" -type f -print -quit)" ]]; then
    (cd "${root}" && VIRTUAL_ENV="${venv}" PATH="${venv}/bin:${PATH}" PYO3_PYTHON="${venv}/bin/python" \
        maturin develop --quiet --release --manifest-path py_ext/Cargo.toml)
    touch "${stamp}"
fi
"${venv}/bin/python" -c "import hand_orientation" \
    || { echo "the hand_orientation module does not import in .venv" >&2; false; }
echo "hand_orientation for Python in .venv"

echo "==> setup complete; for a shell with the ROS packages and tools:  source scripts/env.sh"
