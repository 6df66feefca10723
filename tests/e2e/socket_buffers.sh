# Sourced by tests/run_all.sh and tests/e2e/under_load.sh. The large-cloud readers of the e2e
# suite ask Fast DDS for UDP buffers of net.core.rmem_max (at most 64 MiB; launch_notes.md,
# "Large clouds: socket buffers"), and need at least 4 MiB: with the kernel's default 212,992
# bytes a reader keeps 3 of a 1 M-point cloud's 197 datagrams. A lower limit is raised to 4 MiB
# for the run when we may (root), and put back on exit. (The limit is machine-wide: a network
# namespace cannot set it.)
need=$((4 << 20))
raised_rmem=0
# Puts the limit back if this raised it; the sourcing script calls it from its EXIT trap (or
# lets the trap below do it).
restore_rmem() { if [ "$raised_rmem" = 1 ]; then sysctl -qw net.core.rmem_max="$old_rmem"; fi; }
trap restore_rmem EXIT
old_rmem=$(sysctl -n net.core.rmem_max)
if [ "$old_rmem" -lt "$need" ]; then
  if [ "$(id -u)" = 0 ] && sysctl -qw net.core.rmem_max=$need; then
    echo "net.core.rmem_max $old_rmem -> $need for the run"
    raised_rmem=1
  else
    echo "net.core.rmem_max is $old_rmem (< $need) and cannot be raised here: the large-cloud tests will say so"
  fi
fi
