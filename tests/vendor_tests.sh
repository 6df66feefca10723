#!/usr/bin/env bash
# The unit tests of the vendored crates' patches (vendor/*/PATCHED.md): rustdds' send buffer,
# reader sample cache and deadline timer, and ros2-client's dropped endpoints. The vendored
# crates are not workspace members (they are [patch]es, their dev-dependencies stripped), so each
# is copied out, given what it needs back, and tested there against this workspace's Cargo.lock
# and target dir. Without --release (cargo test's debug profile): nothing of the workspace's
# release build is reused either way (these workspaces unify other features), and a debug build
# of the 131 units takes 96 s here against 134 s in release (after the workspace's fresh build).
# rustdds' tests open no socket; ros2-client's opens a DDS participant, so it runs in the
# loopback-only network namespace (tests/e2e/netns.sh).
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
# Every build below in the workspace's target dir.
export CARGO_TARGET_DIR=$root/target
# A fixed place, the files' times kept: a second run rebuilds nothing.
work=${TMPDIR:-/tmp}/particle_sim_vendor_tests
rm -rf "$work" && mkdir -p "$work"
# copy_out CRATE TOML: vendor/CRATE into $work/CRATE with this workspace's lock, TOML appended to
# its Cargo.toml (a workspace of its own, what its tests need).
copy_out() {
  cp -a "$root/vendor/$1" "$work/$1"
  cp "$root/Cargo.lock" "$work/$1/"
  printf '%s' "$2" >> "$work/$1/Cargo.toml"
}
copy_out rustdds $'\n[workspace]\n\n[dev-dependencies]\nhex-literal = "0.4"\nanyhow = "1"\ntest-log = "0.2"\ntest-case = "3"\n'
(cd "$work/rustdds" && cargo test --lib -- rtps::writer_send_buffer dds::with_key::datasample_cache rtps::reader::tests::only_a_finite_deadline_is_timed)
# ros2-client's tests also compile the zenoh backend's wire-format module, which needs sha2 and
# xxhash-rust.
copy_out ros2-client $'\n[workspace]\n\n[dev-dependencies]\nsha2 = "0.10"\nxxhash-rust = { version = "0.8", features = ["xxh3"] }\n\n[patch.crates-io]\nrustdds = { path = "'"$root"$'/vendor/rustdds" }\n'
cd "$work/ros2-client"
features=dds,kilted,mio_1,mio_06
# Built out here (the namespace reaches no registry), run in there.
cargo test --no-default-features --features $features --lib --no-run
bash "$root/tests/e2e/netns.sh" cargo test --no-default-features --features $features --lib node::tests::dropped_endpoints_leave_the_node_entry
