#!/usr/bin/env bash
# Regenerate docs/images/rerun_viewer.png: the native Rerun viewer on a short recording,
# headless, under Xvfb with Mesa's software Vulkan (llvmpipe). Debian, as root:
#   apt-get install -y xvfb mesa-vulkan-drivers libvulkan1 libxkbcommon-x11-0 libxcursor1 \
#                      libxrandr2 libxi6 libgl1 libegl1
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
work="$(mktemp -d)"
cd "$work"
python "$root/scenarios/helix.py" --plant mujoco --controller known --duration 12 \
  --save demo.rrd --quiet --width 480 --height 360
# The project's default layout, with the time cursor following to the end of the data.
python - <<'PY'
import rerun.blueprint as rrb
from armftc.recording import make_blueprint
bp = make_blueprint(has_phi=True, has_video=True)
rrb.Blueprint(bp.root_container,
              rrb.TimePanel(state="expanded", timeline="sim_time", play_state="following"),
              collapse_panels=False).save("armftc_helix", "follow.rbl")
PY
# Piping through stdin loads everything before the screenshot; RUST_LOG hides notifications.
cat demo.rrd follow.rbl | RUST_LOG=error timeout 120 \
  xvfb-run -a -s "-screen 0 1920x1080x24" \
  rerun - --screenshot-to shot.png --window-size 1600x1000
python -c "from PIL import Image; Image.open('shot.png').convert('RGB').resize((1600, 1000)).save('$root/docs/images/rerun_viewer.png')"
echo "wrote $root/docs/images/rerun_viewer.png"
