#!/usr/bin/env bash
# tools/env.sh: the hdd_spindle_sim environment (.venv + the colcon install tree in install/).
#
#   tools/env.sh COMMAND [ARGS...]   run one command in it, e.g. tools/env.sh python -m pytest tests
#   source tools/env.sh              set it up in the current bash/zsh shell
#
# Run tools/setup.sh first (tools/test and tools/rig-example do). This activates .venv, sources
# install/local_setup.{bash,zsh} (PATH with bin/, PYTHONPATH with the install tree that holds
# hdd_spindle_sim + the generated hdd_spindle_sim.msg/.srv, LD_LIBRARY_PATH with install/.../lib for
# the generated typesupport libraries, AMENT_PREFIX_PATH), and sets PYTHONSAFEPATH=1 so that
# `python -m ...` started in the repo root does not put the source tree (which has no msg/) in
# front of the install tree. With the ROS 2 wheels, AMENT_PREFIX_PATH also gets the venv (where
# std_msgs etc. live). ROS_DOMAIN_ID / ROS_AUTOMATIC_DISCOVERY_RANGE are left as you set them.
if [[ -n "${ZSH_VERSION:-}" ]]; then
  _hdd_self="${(%):-%x}"; _hdd_shell=zsh
else
  _hdd_self="${BASH_SOURCE[0]}"; _hdd_shell=bash
fi
_hdd_root="$(cd "$(dirname "$_hdd_self")/.." && pwd)"
_hdd_sourced=0
if [[ -n "${ZSH_VERSION:-}" ]]; then
  [[ "${ZSH_EVAL_CONTEXT:-}" == *:file* ]] && _hdd_sourced=1
elif [[ "${BASH_SOURCE[0]}" != "$0" ]]; then
  _hdd_sourced=1
fi

_hdd_env_fail() {
  echo "env.sh: error: $*" >&2
  if ((_hdd_sourced)); then return 1; else exit 1; fi
}

if [[ ! -x "$_hdd_root/.venv/bin/python" ]]; then
  _hdd_env_fail "no .venv in $_hdd_root: run tools/setup.sh first"
elif [[ ! -f "$_hdd_root/install/local_setup.$_hdd_shell" ]]; then
  _hdd_env_fail "no install/ in $_hdd_root: run tools/setup.sh first"
else
  # shellcheck disable=SC1091
  VIRTUAL_ENV_DISABLE_PROMPT=${VIRTUAL_ENV_DISABLE_PROMPT:-1} source "$_hdd_root/.venv/bin/activate"
  # With the wheels, std_msgs & co. live in the venv; a system ROS 2 has its own prefix already.
  if [[ -n "$(ls "$_hdd_root"/.venv/lib/python3*/site-packages/ros_wheels_bootstrapper.pth 2>/dev/null)" ]]; then
    case ":${AMENT_PREFIX_PATH:-}:" in
      *":$_hdd_root/.venv:"*) ;;
      *) export AMENT_PREFIX_PATH="$_hdd_root/.venv${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}" ;;
    esac
  fi
  # colcon's per-workspace script: only this workspace, no chaining to other prefixes.
  COLCON_CURRENT_PREFIX="$_hdd_root/install" source "$_hdd_root/install/local_setup.$_hdd_shell"
  export PYTHONSAFEPATH=1
  if ((!_hdd_sourced)); then
    (($#)) || _hdd_env_fail "usage: tools/env.sh COMMAND [ARGS...]  (or: source tools/env.sh)"
    exec "$@"
  fi
fi
unset _hdd_self _hdd_shell _hdd_root _hdd_sourced
