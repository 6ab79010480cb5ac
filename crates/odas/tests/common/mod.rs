#![allow(dead_code)]
use std::path::PathBuf;

pub const SCENES: [&str; 4] = [
    "caller_only",
    "caller_vs_phone",
    "caller_vs_speaker",
    "rotating_caller",
];

/// The real ODAS captures: `$AD_ODAS_CAPTURES`, else `<repo>/../shared/odas-captures`.
pub fn captures_dir() -> PathBuf {
    let dir = match std::env::var_os("AD_ODAS_CAPTURES") {
        Some(d) => PathBuf::from(d),
        None => PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/odas-captures"),
    };
    assert!(
        dir.join("caller_only/sst.json").is_file(),
        "ODAS captures not found at {} (set AD_ODAS_CAPTURES)",
        dir.display()
    );
    dir
}

pub fn scene(name: &str) -> PathBuf {
    captures_dir().join(name)
}

pub fn read(name: &str, file: &str) -> Vec<u8> {
    std::fs::read(scene(name).join(file)).unwrap()
}
