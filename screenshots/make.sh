#!/usr/bin/env bash
# Screenshots of the real previewer window under Xvfb (Mesa llvmpipe), at a fixed window size.
# Needs: xvfb xauth imagemagick x11-apps xdotool libx11-6 libxcursor1 libxi6 libxkbcommon-x11-0 libgl1
# libegl1 libgl1-mesa-dri. The state of each shot is set with the previewer's PENUMBRA_* hooks
# (README, "Previewer"); the script waits for the app's "render finished" log line.
# SHOTS="previewer-spp previewer-class" makes only the named shots.
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/penumbra-target}"
# The target folder may be shared with other checkouts: run a private copy of this build
# (or PENUMBRA_BIN, a binary built before).
BIN=$(mktemp /tmp/penumbra-shots.XXXXXX)
if [ -n "${PENUMBRA_BIN:-}" ]; then
  cp "$PENUMBRA_BIN" "$BIN"
else
  cargo build --release
  cp "$CARGO_TARGET_DIR/release/penumbra" "$BIN"
fi
chmod +x "$BIN"
OUT=screenshots
W=1180 H=720
DISPLAY_NUM="${DISPLAY_NUM:-:97}"
CONVERT=/usr/bin/convert

Xvfb "$DISPLAY_NUM" -screen 0 ${W}x${H}x24 -nolisten tcp >/dev/null 2>&1 &
XVFB=$!
trap 'kill $XVFB 2>/dev/null || true; rm -f "$BIN"' EXIT
sleep 1
export DISPLAY="$DISPLAY_NUM"


# shot NAME TIMEOUT_SECONDS [VAR=VALUE ...]: start the app with the hooks, wait until the render
# finished (or the timeout), give it a moment to present the frame, capture the screen.
shot() {
  local name=$1 timeout=$2
  shift 2
  if [ -n "${SHOTS:-}" ] && [[ " $SHOTS " != *" $name "* ]]; then
    return 0
  fi
  local log
  log=$(mktemp)
  env PENUMBRA_FRESH=1 PENUMBRA_THREADS="${PENUMBRA_THREADS:-2}" PENUMBRA_NO_DIALOG=1 PENUMBRA_WINDOW_WIDTH=$W PENUMBRA_WINDOW_HEIGHT=$H \
    "$@" "$BIN" 2>"$log" &
  local app=$!
  local t=0
  until grep -q "render finished" "$log"; do
    sleep 0.5
    t=$((t + 1))
    if [ $t -ge $((timeout * 2)) ]; then
      echo "timeout waiting for $name" >&2
      break
    fi
  done
  sleep 1
  # The pointer off the image (a motion event the window sees), or the pixel inspector shows.
  xdotool mousemove 600 $((H - 1)) mousemove 1 $((H - 1))
  sleep 1
  xwd -root -silent | "$CONVERT" xwd:- "$OUT/$name.png"
  grep "render finished" "$log" | tail -1 || true
  kill "$app" 2>/dev/null || true
  wait "$app" 2>/dev/null || true
  rm -f "$log"
  echo "wrote $OUT/$name.png"
}

# Converged shots use 4 samples per pixel (not the scene's 16) to keep the script to minutes on a
# small machine; the light samples stay at the scene's 40.
shot previewer-area 900 PENUMBRA_SPP=4
shot previewer-point 300 PENUMBRA_LIGHT=point
# Mid-convergence: stop after the two previews (blocky, then full resolution) and the first two
# real passes (2 of 16 spp).
shot previewer-mid 600 PENUMBRA_MAX_PASSES=4
shot previewer-dusk 900 PENUMBRA_SPP=4 PENUMBRA_SCHEME=dusk
# The false-color view modes (display only; the render is the one the image mode would show).
# Samples per pixel at the scene's 16 spp with the previewer's default noise threshold (0.01):
# smooth pixels stop after their pair, edges, shadow boundaries and noisy penumbrae go on.
shot previewer-spp 900 PENUMBRA_VIEW=samples
shot previewer-class 900 PENUMBRA_SPP=4 PENUMBRA_VIEW=class
# The ACES tone curve (display only), camera bookmarks in the Camera section, a render region.
shot previewer-aces 900 PENUMBRA_SPP=4 PENUMBRA_TONE=aces
shot previewer-gi 900 PENUMBRA_SPP=32 PENUMBRA_GI=path
shot previewer-radiosity 900 PENUMBRA_SPP=8 PENUMBRA_GI=radiosity
shot previewer-views 900 PENUMBRA_SPP=4 PENUMBRA_VIEWS=start,overview
shot previewer-region 900 PENUMBRA_SPP=16 PENUMBRA_REGION=250,190,150,120
