//! Bakes the packed intro into the stub: `cargo xtask dist` sets
//! RAYTRO_PACKED (file of the coded stream), RAYTRO_UNPACKED_LEN,
//! RAYTRO_MODEL ("BITS LIMIT RATE C,C,... M,M,...": the model's parameters, see
//! src/cm.rs) and RAYTRO_BRANCHES ("none", or the file
//! range "START END" that went through the branch filter), and this script turns
//! them into constants; it also links the stub without libc or start files.

use std::{env, fs, path::Path};

fn var(name: &str) -> String {
    println!("cargo:rerun-if-env-changed={name}");
    env::var(name).unwrap_or_else(|_| panic!("{name} is not set: build the stub with `cargo xtask dist`"))
}

fn main() {
    let packed = var("RAYTRO_PACKED");
    println!("cargo:rerun-if-changed={packed}");
    let packed_len = fs::metadata(&packed).unwrap_or_else(|e| panic!("{packed}: {e}")).len();
    let unpacked_len: usize = var("RAYTRO_UNPACKED_LEN").parse().expect("RAYTRO_UNPACKED_LEN");
    let model = var("RAYTRO_MODEL");
    let [bits, limit, rate, contexts, mixers] = model.split(' ').collect::<Vec<_>>()[..] else {
        panic!("RAYTRO_MODEL must be BITS LIMIT RATE C,C,... M,M,...")
    };
    let number = |s: &str| -> u32 { s.parse().unwrap_or_else(|_| panic!("RAYTRO_MODEL: {s:?} is not a number")) };
    let (bits, limit, rate) = (number(bits), number(limit), number(rate));
    let list = |s: &str| -> Vec<u32> { s.split(',').filter(|c| !c.is_empty()).map(number).collect() };
    let (contexts, mixers) = (list(contexts), list(mixers));
    assert!(contexts.len() <= 24 && contexts.iter().all(|&c| c < 256), "RAYTRO_MODEL: bad contexts");
    assert!(mixers.len() <= 4 && mixers.iter().all(|&m| m <= 8) && (4..=26).contains(&bits) && limit < 256, "RAYTRO_MODEL out of range");
    let branches = var("RAYTRO_BRANCHES");
    let filter = match branches.split(' ').collect::<Vec<_>>()[..] {
        ["none"] => "None".to_string(),
        [start, end] => {
            let (start, end): (usize, usize) = (start.parse().unwrap(), end.parse().unwrap());
            assert!(start <= end && end <= unpacked_len, "RAYTRO_BRANCHES: range outside the payload");
            format!("Some(({start}, {end}))")
        }
        _ => panic!("RAYTRO_BRANCHES: expected none or START END"),
    };
    let generated = format!(
        "const UNPACKED_LEN: usize = {unpacked_len};\n\
         const PARAMS: cm::Params = cm::Params {{ contexts: &{contexts:?}, mixers: &{mixers:?}, table_bits: {bits}, limit: {limit}, rate: {rate} }};\n\
         const BRANCHES: Option<(usize, usize)> = {filter};\n\
         static PACKED: [u8; {packed_len}] = *include_bytes!({packed:?});\n"
    );
    let out = Path::new(&env::var("OUT_DIR").unwrap()).join("payload.rs");
    fs::write(out, generated).unwrap();

    // A static executable with only our own `_start`, laid out by stub.ld
    // as one segment; no PIE, build id or RELRO.
    let script = Path::new(&env::var("CARGO_MANIFEST_DIR").unwrap()).join("stub.ld");
    println!("cargo:rerun-if-changed={}", script.display());
    for arg in ["-nostartfiles", "-nostdlib", "-static", "-no-pie", "-Wl,--gc-sections,-z,norelro,--build-id=none,--no-eh-frame-hdr"] {
        println!("cargo:rustc-link-arg-bins={arg}");
    }
    println!("cargo:rustc-link-arg-bins=-Wl,-T,{}", script.display());
}
