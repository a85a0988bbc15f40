#!/usr/bin/env bash
# make test-cluster: start a single-node SLURM on this machine (tests/cluster/slurm.sh), run the
# cluster tests (tests/cluster/test_slurm.py: config/test.yaml through the SLURM executor against a
# local run, a failing job, a study killed mid-run and resumed, batches at their time and memory
# limits, a job killed by the scheduler),
# then stop the daemons by their PIDs, whatever happened.
set -euo pipefail
cd "$(dirname "$0")/../.."
if ! reason=$(bash tests/cluster/slurm.sh check); then
    echo "test-cluster: skipped: this machine cannot run SLURM ($reason)"
    exit 0
fi
export PICTUNE_SLURM_DIR=${PICTUNE_SLURM_DIR:-/tmp/pictune-slurm}
start=$(date +%s%N)
rc=0
bash tests/cluster/slurm.sh start || rc=$?
# 5: another run's cluster is up here (slurm.sh says which); leave it running
[ "$rc" = 5 ] && exit 1
trap 'bash tests/cluster/slurm.sh stop' EXIT
[ "$rc" = 0 ] || exit "$rc"
echo "test-cluster: SLURM started in $(( ($(date +%s%N) - start) / 1000000 )) ms"
export PATH="$PWD/.venv/bin:$PATH"  # cluster jobs inherit it (sbatch --export=ALL)
export PICTUNE_TEST_CLUSTER=1
.venv/bin/python -m pytest -q -s -p no:cacheprovider --durations=0 tests/cluster "$@"  # -s, --durations: the timings
