//! The binary finds libtorch through its rpath, with no LD_LIBRARY_PATH.
use std::process::Command;

#[test]
fn torch_libraries_resolve_without_ld_library_path() {
    let output = Command::new("ldd")
        .arg(env!("CARGO_BIN_EXE_mcmot"))
        .env_remove("LD_LIBRARY_PATH")
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&output.stdout);
    assert!(!text.contains("not found"), "unresolved libraries:\n{text}");
    let torch = text
        .lines()
        .find(|l| l.contains("libtorch_cpu.so"))
        .expect("linked against libtorch_cpu");
    assert!(torch.contains("=> /"), "{torch}");
    let run = Command::new(env!("CARGO_BIN_EXE_mcmot"))
        .arg("--version")
        .env_remove("LD_LIBRARY_PATH")
        .output()
        .unwrap();
    assert!(run.status.success());
}
