//! Link arguments that shrink the executable, each measured in docs/64k.md;
//! the song parsed here into a Rust `static`, so that the executable
//! carries no song parser and no song text; and the timeline without its
//! comments and indentation (`minify.rs`).

use std::fmt::Write as _;

mod minify;

fn main() {
    let dir = std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR");
    // A fixed load address: no relative relocations for every pointer in the
    // data (the code is position-independent either way).
    println!("cargo::rustc-link-arg-bins=-no-pie");
    // Nothing unwinds (panic = "abort"): the unwind tables are dead weight.
    println!("cargo::rustc-link-arg-bins=-Wl,-T,{dir}/no-unwind.ld");
    println!("cargo::rerun-if-changed=build.rs");
    println!("cargo::rerun-if-changed=no-unwind.ld");
    song(&dir);
    timeline(&dir);
}

/// Writes `$OUT_DIR/intro.timeline`: `assets/intro.timeline`, minified.
/// The presenter still parses it (and fails in one line if it does not).
fn timeline(dir: &str) {
    let path = format!("{dir}/../assets/intro.timeline");
    println!("cargo::rerun-if-changed={path}");
    println!("cargo::rerun-if-changed=minify.rs");
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    let out_dir = std::env::var("OUT_DIR").expect("cargo sets OUT_DIR");
    std::fs::write(format!("{out_dir}/intro.timeline"), minify::minify(&text)).expect("OUT_DIR is writable");
}

/// Writes `$OUT_DIR/song.rs`: `assets/intro.song` as a `Song` expression.
fn song(dir: &str) {
    let path = format!("{dir}/../assets/intro.song");
    println!("cargo::rerun-if-changed={path}");
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    let song = raytro_synth::Song::parse(&text).unwrap_or_else(|e| {
        panic!("{path}:{}:{}: {} ({:?})", e.line, e.column, e.message, e.found(&text))
    });
    let debug = format!("{song:?}");
    // `Debug` names the variants bare; the two enums share `Off`.
    let mut rust = String::new();
    let mut rest = debug.as_str();
    while let Some(at) = rest.find(": ") {
        let field = &rest[..at];
        let field = &field[field.rfind(|c: char| !c.is_alphanumeric() && c != '_').map_or(0, |i| i + 1)..];
        rust.push_str(&rest[..at + 2]);
        match field {
            "wave" | "wave2" => rust.push_str("Wave::"),
            "filter" => rust.push_str("Filter::"),
            _ => {}
        }
        rest = &rest[at + 2..];
    }
    rust.push_str(rest);
    let mut out = String::new();
    writeln!(out, "{{ use raytro_synth::{{Filter, Patch, Pattern, Placement, Ramp, Song, Track, Wave}}; {rust} }}").unwrap();
    let out_dir = std::env::var("OUT_DIR").expect("cargo sets OUT_DIR");
    std::fs::write(format!("{out_dir}/song.rs"), out).expect("OUT_DIR is writable");
}
