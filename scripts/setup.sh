#!/usr/bin/env bash
# Installs every Debian package pantilt-follow needs. Idempotent and non-interactive:
# packages already installed are skipped, and apt is not touched when nothing is missing.
set -euo pipefail

PACKAGES=(
  build-essential cmake pkg-config
  libeigen3-dev            # models, control: linear algebra
  libceres-dev             # models templated on ceres::Jet; Ceres MPC backend
  coinor-libipopt-dev      # Ipopt MPC backend
  libyaml-cpp-dev          # scenario and config files
  nlohmann-json3-dev       # summary.json
  libopencv-dev            # perception, rendered camera
  libcli11-dev             # command-line parsing
  libspdlog-dev            # logging
  libgtest-dev libgmock-dev
  libbenchmark-dev
  python3-matplotlib python3-numpy   # plots, with Debian's /usr/bin/python3
  python3-onnx             # scripts/rewrite_onnx_{clip,speed}.py (the shipped NanoTrack graphs; a test remakes the fast ones)
  # Slurm and munge: the job-array templates (scripts/slurm) and their program test, which starts
  # its own daemons from a temporary folder (scripts/slurm/local_cluster.sh)
  munge slurm-client slurmctld slurmd
)
# Packages that ship a system service: the install must not start it (see below).
SERVICE_PACKAGES=" munge slurmctld slurmd "

missing=()
for pkg in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$pkg")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: all ${#PACKAGES[@]} packages already installed"
  exit 0
fi

echo "setup: installing ${missing[*]}"
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
# Debian starts a service when its package is installed unless /usr/sbin/policy-rc.d says no
# (exit 101; container images ship one). Where there is none, one stands for the install only,
# so no munged, slurmctld or slurmd starts system-wide; the project's tests start their own.
policy=/usr/sbin/policy-rc.d
needs_policy=0
for pkg in "${missing[@]}"; do
  case "$SERVICE_PACKAGES" in *" $pkg "*) [ -e "$policy" ] || needs_policy=1 ;; esac
done
if [ "$needs_policy" = 1 ]; then
  trap '$SUDO rm -f "$policy"' EXIT
  printf '#!/bin/sh\n# scripts/setup.sh: no service starts during this install\nexit 101\n' \
    | $SUDO tee "$policy" > /dev/null
  $SUDO chmod 755 "$policy"
fi
$SUDO apt-get update -q
$SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
