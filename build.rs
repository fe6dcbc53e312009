//! Checks the built-in timeline and song at build time: a mistake in
//! `assets/intro.timeline` or `assets/intro.song` fails the build with
//! `file:line:column: reason`.

fn main() {
    check("assets/intro.timeline", |src| raytro_engine::timeline::Timeline::parse(src).map(drop).map_err(|e| (e.line, e.column, e.message, e.found(src).to_string())));
    check("assets/intro.song", |src| raytro_synth::Song::parse(src).map(drop).map_err(|e| (e.line, e.column, e.message, e.found(src).to_string())));
}

/// Parses the file at `path` with `parse`, failing the build on an error.
fn check(path: &str, parse: impl Fn(&str) -> Result<(), (u32, u32, &'static str, String)>) {
    println!("cargo::rerun-if-changed={path}");
    let src = std::fs::read_to_string(path).unwrap_or_else(|e| fail(&format!("{path}: {e}")));
    if let Err((line, column, message, found)) = parse(&src) {
        let found = if found.is_empty() { String::new() } else { format!(" `{found}`") };
        fail(&format!("{path}:{line}:{column}: {message}{found}"));
    }
}

fn fail(message: &str) -> ! {
    eprintln!("error: {message}");
    std::process::exit(1);
}
