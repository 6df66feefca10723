#!/usr/bin/env bash
# The unit tests of the vendored crates' patches (vendor/*/PATCHED.md): rustdds' send buffer, and
# ros2-client's dropped endpoints. The vendored crates are not workspace members (they are
# [patch]es, their dev-dependencies stripped), so each is copied out, given what it needs back,
# and tested there against this workspace's Cargo.lock and target dir. The send buffer's tests
# open no socket; ros2-client's opens a DDS participant, so it runs in the loopback-only
# network namespace (tests/e2e/netns.sh).
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
# A fixed place, the files' times kept: a second run rebuilds nothing.
work=${TMPDIR:-/tmp}/particle_sim_vendor_tests
rm -rf "$work" && mkdir -p "$work"
cp -a vendor/rustdds "$work/rustdds"
cp Cargo.lock "$work/rustdds/"
printf '\n[workspace]\n\n[dev-dependencies]\nhex-literal = "0.4"\nanyhow = "1"\ntest-log = "0.2"\ntest-case = "3"\n' >> "$work/rustdds/Cargo.toml"
cd "$work/rustdds"
CARGO_TARGET_DIR="$root/target/vendor-tests" cargo test --release --lib rtps::writer_send_buffer
cp -a "$root/vendor/ros2-client" "$work/ros2-client"
cp "$root/Cargo.lock" "$work/ros2-client/"
# Its tests also compile the zenoh backend's wire-format module, which needs these two.
printf '\n[workspace]\n\n[dev-dependencies]\nsha2 = "0.10"\nxxhash-rust = { version = "0.8", features = ["xxh3"] }\n\n[patch.crates-io]\nrustdds = { path = "%s/vendor/rustdds" }\n' "$root" >> "$work/ros2-client/Cargo.toml"
cd "$work/ros2-client"
features=dds,kilted,mio_1,mio_06
CARGO_TARGET_DIR="$root/target/vendor-tests" cargo test --release --no-default-features --features $features --lib --no-run
bash "$root/tests/e2e/netns.sh" env CARGO_TARGET_DIR="$root/target/vendor-tests" \
  cargo test --release --no-default-features --features $features --lib node::tests::dropped_endpoints_leave_the_node_entry
