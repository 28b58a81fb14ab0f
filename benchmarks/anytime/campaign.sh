#!/usr/bin/env bash
# Issue 14's wall-clock campaign: strap+ds on the authors' three settings at 0.05..30 s.
# Run from the root of a snapshot of the commit under test (git archive), as
#   bash benchmarks/anytime/campaign.sh HEADLINE_RUNS_DIR OTHER_RUNS_DIR DENSE_RUNS_DIR
# (the 0.1 s rows apart, so that `dbrp bench report` sees one time limit per folder)
# The authors' files are given by path; nothing in the product reads them.
set -euo pipefail
OUT01=$1; OUT=$2; DENSE=$3
S=/work/shared/benchmarks/paper/scenes
DBRP="env PYTHONPATH=$PWD /work/main/.venv/bin/python -m dbrp_console.cli"
files() { for n in 4 5 6 7 8; do echo $S/$1/n$n.jsonl; done; }
ALL="$(files phi_0.2/g100.100) $(files phi_0.2/g101.201) $(files phi_0.5/g100.100)"
# stratified samples: 8 scenes per n (ids 0, 5, .., 35) at 5 s, 2 per n (ids 0, 20) at 30 s
sample() { for f in $ALL; do for k in $@; do echo "$f#$k"; done; done; }
uptime
# the headline: 0.1 s, one worker
$DBRP bench --scenes $ALL --planners strap+ds --time-limit 0.1 --workers 1 --seed 0 --out $OUT01
uptime
# every dense scene (phi = 0.5, both tables, n = 3..8) at 0.1 s: solved or proved infeasible?
$DBRP bench --scenes $S/phi_0.5 --planners strap+ds --time-limit 0.1 --workers 1 --seed 0 --out $DENSE
uptime
for T in 0.05 0.25 0.5 1; do
  $DBRP bench --scenes $ALL --planners strap+ds --time-limit $T --workers 2 --seed 0 --out $OUT
  uptime
done
$DBRP bench --scenes $(sample 0 5 10 15 20 25 30 35) --planners strap+ds --time-limit 5 --workers 2 --seed 0 --out $OUT
uptime
$DBRP bench --scenes $(sample 0 20) --planners strap+ds --time-limit 30 --workers 2 --seed 0 --out $OUT
uptime
