#!/usr/bin/env bash
# Issue 14's wall-clock campaign: strap+ds on the authors' three settings at 0.05..30 s.
# Run from the root of a snapshot of the commit under test (git archive), as
#   bash benchmarks/anytime/campaign.sh main HEADLINE_RUNS_DIR OTHER_RUNS_DIR DENSE_RUNS_DIR
#   bash benchmarks/anytime/campaign.sh sample5 OTHER_RUNS_DIR
#   bash benchmarks/anytime/campaign.sh sample30 OTHER_RUNS_DIR
# (the 0.1 s rows apart, so that `dbrp bench report` sees one time limit per folder).
# The authors' files are given by path (PAPER_SCENES: their scenes folder); nothing in the
# product reads them. PYTHON: the interpreter with the project's dependencies.
set -euo pipefail
S=${PAPER_SCENES:?set PAPER_SCENES to the paper scenes folder (benchmarks/paper/scenes)}
DBRP="env PYTHONPATH=$PWD ${PYTHON:-python} -m dbrp_console.cli"
files() { for n in 4 5 6 7 8; do echo $S/$1/n$n.jsonl; done; }
ALL="$(files phi_0.2/g100.100) $(files phi_0.2/g101.201) $(files phi_0.5/g100.100)"
sample() { for f in $ALL; do for k in "$@"; do echo "$f#$k"; done; done; }
B="--planners strap+ds --seed 0"
uptime
case $1 in
  main)
    # the headline: 0.1 s, one worker, the full sets
    $DBRP bench --scenes $ALL $B --time-limit 0.1 --workers 1 --out "$2"; uptime
    # every dense scene (phi = 0.5, both tables, n = 3..8) at 0.1 s: solved or proved infeasible?
    $DBRP bench --scenes $S/phi_0.5 $B --time-limit 0.1 --workers 1 --out "$4"; uptime
    for T in 0.05 0.25 0.5 1; do
      $DBRP bench --scenes $ALL $B --time-limit $T --workers 2 --out "$3"; uptime
    done ;;
  # stratified samples: 4 scenes per n (ids 0, 10, 20, 30) at 5 s, 1 per n (id 7) at 30 s
  sample5) $DBRP bench --scenes $(sample 0 10 20 30) $B --time-limit 5 --workers 1 --out "$2" ;;
  sample30) $DBRP bench --scenes $(sample 7) $B --time-limit 30 --workers 1 --out "$2" ;;
esac
uptime
