#!/usr/bin/env bash
# Prove that real LeRobot (v2.1 codebase) loads our LeRobot export of the committed sample recording.
#
#   scripts/lerobot_check.sh [VENV]        # VENV defaults to .venv-lerobot (relative to the repo root)
#
# 1. creates VENV (python3.11, or $PYTHON) unless it exists, and installs requirements/lerobot.txt
#    into it with --no-deps (exact pins; ~6 GB, torch + CUDA wheels; a second run only verifies them);
#    torchcodec (LeRobot's default decoder) only when the system has FFmpeg 4-7 shared libraries,
#    or TORCHCODEC=yes to apt-get them (Debian 12, root); TORCHCODEC=no never installs it;
# 2. exports data/sample with the project's .venv/bin/vt-dataset (or $VT_DATASET), schema
#    visible_touch_xarm, variants none and multi_arrows, into a temporary folder;
# 3. runs scripts/check_lerobot_load.py in VENV on both datasets (every frame, with the pyav backend,
#    torchcodec when installed, and LeRobot's default; openpi-style action chunks; stats).
# Exits non-zero on the first failure, with the check script's message naming dataset, frame and key.
set -euo pipefail

cd "$(dirname "$0")/.."
VENV=${1:-.venv-lerobot}
PYTHON=${PYTHON:-python3.11}
VT_DATASET=${VT_DATASET:-.venv/bin/vt-dataset}
TORCHCODEC=${TORCHCODEC:-auto}
REQS=requirements/lerobot.txt
start=$(date +%s)

if [ ! -x "$VT_DATASET" ]; then
    echo "lerobot_check: $VT_DATASET not found (the project venv; set VT_DATASET)" >&2
    exit 1
fi
case "$TORCHCODEC" in auto|yes|no) ;; *) echo "lerobot_check: TORCHCODEC must be auto, yes or no" >&2; exit 2;; esac

if [ ! -x "$VENV/bin/python" ]; then
    echo "lerobot_check: creating $VENV"
    "$PYTHON" -m venv "$VENV"
fi
grep -v '^torchcodec==' "$REQS" > "$VENV/lerobot-reqs.txt"
echo "lerobot_check: installing $REQS (no deps) into $VENV"
"$VENV/bin/pip" install --quiet --no-deps -r "$VENV/lerobot-reqs.txt"

ffmpeg_libs() { ldconfig -p | grep -Eq 'libavutil\.so\.(56|57|58|59)\b'; }
if [ "$TORCHCODEC" = yes ] && ! ffmpeg_libs; then
    echo "lerobot_check: installing FFmpeg shared libraries (Debian 12) for torchcodec"
    apt-get update -qq
    apt-get install -y -qq --no-install-recommends libavutil57 libavcodec59 libavformat59 libavdevice59 \
        libavfilter8 libswscale6 libswresample4 > /dev/null
fi
backends=pyav,default
if [ "$TORCHCODEC" != no ] && ffmpeg_libs; then
    "$VENV/bin/pip" install --quiet --no-deps "$(grep '^torchcodec==' "$REQS")"
    backends=pyav,torchcodec,default
else
    # Without FFmpeg libraries an installed torchcodec would break LeRobot's default backend.
    "$VENV/bin/pip" uninstall --quiet -y torchcodec > /dev/null 2>&1 || true
    echo "lerobot_check: no torchcodec (no FFmpeg shared libraries or TORCHCODEC=no): default backend = pyav"
fi
setup=$(date +%s)

out=$(mktemp -d "${TMPDIR:-/tmp}/lerobot-check.XXXXXX")
trap 'rm -rf "$out"' EXIT
"$VT_DATASET" export data/sample --rig config/rig/xarm7_d435.yaml --scale data/sample/scale.yaml \
    --baseline-samples 5 --schema visible_touch_xarm --task 'pick up the red cube' \
    --variant none,multi_arrows --format lerobot -o "$out" --no-progress
exported=$(date +%s)

"$VENV/bin/python" scripts/check_lerobot_load.py --backends "$backends" "$out/none" "$out/multi_arrows"
end=$(date +%s)
echo "lerobot_check: passed in $((end - start)) s (venv $((setup - start)) s, export $((exported - setup)) s," \
     "check $((end - exported)) s)"
