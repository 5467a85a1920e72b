//! Contract: a damaged file is an error that names it, never an abort. A length prefix
//! that claims 2⁶² bytes (a flipped bit in a log or plan) must not be allocated.

mod common;

use std::process::{Command, Stdio};
use swarmshow::files::PlanFile;

use swarmshow::log::{LOG_FORMAT_VERSION, LOG_MAGIC, RunLog};
use swarmshow::planning::Plan;

/// bincode's varint for a u64 that does not fit 32 bits: the marker 253, then 8 bytes.
fn huge_length() -> Vec<u8> {
    let mut v = vec![253u8];
    v.extend_from_slice(&(1u64 << 62).to_le_bytes());
    v
}

#[test]
fn a_log_claiming_a_huge_record_is_an_error_not_an_abort() {
    let dir = common::scratch(&common::run_id("damagedlog"));
    let mut bytes = LOG_MAGIC.to_vec();
    bytes.extend_from_slice(&LOG_FORMAT_VERSION.to_le_bytes());
    // Record::Header (variant 0) whose scenario text claims 2⁶² bytes.
    bytes.push(0);
    bytes.extend(huge_length());
    bytes.extend_from_slice(b"name = ");
    let path = dir.join("log.bin");
    std::fs::write(&path, &bytes).expect("write the log");
    let err = RunLog::read(&path).expect_err("a damaged log must not read");
    let text = err.to_string();
    assert!(
        text.contains("log.bin") && text.contains("damaged"),
        "{text}"
    );

    // The CLI reports it as bad input (exit 2), not with a signal.
    let paper = common::repo().join("config/paper.toml");
    std::fs::copy(&paper, dir.join("scenario.toml")).expect("scenario");
    let out = Command::new(common::swarmshow_exe())
        .arg("analyze")
        .arg(&dir)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .output()
        .expect("run swarmshow analyze");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(!stderr.contains("memory allocation"), "{stderr}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_plan_claiming_a_huge_vector_is_an_error_not_an_abort() {
    let dir = common::scratch(&common::run_id("damagedplan"));
    let mut bytes = swarmshow::planning::file::MAGIC.to_vec();
    bytes.extend_from_slice(&swarmshow::planning::file::FORMAT_VERSION.to_le_bytes());
    bytes.extend(huge_length());
    bytes.extend_from_slice(&[0u8; 64]);
    let path = dir.join("plan.bin");
    std::fs::write(&path, &bytes).expect("write the plan");
    let err = Plan::load(&path).expect_err("a damaged plan must not load");
    assert!(err.to_string().contains("damaged"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}
