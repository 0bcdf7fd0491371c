#!/bin/sh
# The programs tests/test_viewer_window.py needs: a virtual X screen (Xvfb) and a way to send it
# mouse and key events (xdotool), from Debian's packages. `make test` runs this first, so that a
# fresh machine gets them; where they cannot be installed (no apt-get, not root, no network) it
# says so and the real-window test is skipped (tests/test_viewer.py still drives the same
# callbacks off screen). `.ci/run` sets MR_REQUIRE_WINDOW=1, which makes that skip a failure.
command -v Xvfb >/dev/null && command -v xdotool >/dev/null && exit 0
if command -v apt-get >/dev/null && [ "$(id -u)" = 0 ]; then
    export DEBIAN_FRONTEND=noninteractive
    apt-get install -y -qq --no-install-recommends xvfb xdotool >/dev/null 2>&1 \
        || { apt-get update -qq >/dev/null 2>&1 && apt-get install -y -qq --no-install-recommends xvfb xdotool >/dev/null 2>&1; }
fi
command -v Xvfb >/dev/null && command -v xdotool >/dev/null && exit 0
echo "window_tools: Xvfb and xdotool could not be installed here: tests/test_viewer_window.py will be skipped" >&2
exit 0
