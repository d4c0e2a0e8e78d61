#!/bin/bash
# Issue 29: MetaDrive 40K benchmark run, new tree (eval.workers 1) then e7020be, one after the other, quiet machine.
set -u
T=/work/timing10
lscpu | grep "Model name" > $T/cpu.txt
busy() { awk '/^cpu /{print $2+$3+$4+$7+$8+$9}' /proc/stat; }
one() {  # name dir args...
  local name=$1 dir=$2; shift 2
  rm -rf $T/$name
  local b0=$(busy) t0=$(date +%s.%N)
  (cd $dir && PYTHONPATH=$dir PVP_HITL_METADRIVE_OFFLINE=1 /usr/bin/time -v -o $T/$name.time python bench/metadrive_pvp.py --out $T/$name "$@" > $T/$name.log 2>&1)
  local b1=$(busy) t1=$(date +%s.%N)
  echo "$name wall_s=$(echo "$t1 - $t0" | bc) machine_busy_cpu_s=$(echo "($b1 - $b0)/100" | bc -l) load_after=$(cut -d' ' -f1-3 /proc/loadavg)" >> $T/results.txt
}
echo "commit new: $(git -C /work/t10 rev-parse HEAD)  old: $(git -C /work/base-e70 rev-parse HEAD)" >> $T/results.txt
one new-w1 /work/t10 --eval-workers 1
one old /work/base-e70
touch $T/quiet.done
