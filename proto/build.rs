//! Records the target triple this build is compiled for (the `target` of an agent's build in
//! its lease requests).

fn main() {
    let target = std::env::var("TARGET").unwrap_or_else(|_| "unknown".to_owned());
    println!("cargo:rustc-env=PUSHOFF_TARGET={target}");
    println!("cargo:rerun-if-changed=build.rs");
}
