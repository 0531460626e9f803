#!/usr/bin/env bash
# roslaunch <machine env-loader=...>: run a remote node inside this checkout's env.sh.
repo=$(cd "$(dirname "$0")/.." && pwd)
# shellcheck disable=SC1091
source "$repo/env.sh"
exec "$@"
