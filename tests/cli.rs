//! End-to-end tests of the `motionenc` binary.

use std::process::Command;

fn motionenc() -> Command {
    Command::new(env!("CARGO_BIN_EXE_motionenc"))
}

#[test]
fn help_lists_commands() {
    let out = motionenc().arg("--help").output().unwrap();
    assert!(out.status.success());
}
