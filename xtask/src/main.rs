//! Project tasks. `cargo xtask dist` builds the 64 KiB executable
//! `target/dist/raytro-64k`: the presenter (intro64k/) packed behind the
//! self-extracting stub (packer/stub/), then reports its size, the budget
//! left and where the bytes go, and fails if it is over 65,536 bytes.
//! `cargo xtask test` (what CI runs) does that and runs every test;
//! `cargo xtask lint` (CI runs it too) runs clippy over the three workspaces,
//! and checks that no crate has a module cycle (`cycles.rs`).

mod breakdown;
mod cm;
mod cycles;
mod elf;
mod lzma;
mod pack;
mod parallel;
mod windows;

#[path = "../../packer/stub/src/calls.rs"]
mod calls;
#[path = "../../packer/stub/src/cm.rs"]
mod cm_model;
#[path = "../../intro64k/minify.rs"]
mod minify;

use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};

/// The context-mixing model checks its indices here (see `cm_model::at`).
const CHECKED: bool = true;

/// The size limit of the intro, in bytes.
const BUDGET: usize = 65_536;

const USAGE: &str = "usage: cargo xtask dist [--payload ELF] | test | lint | windows | cm-search [ELF]
  dist             build intro64k, pack it into target/dist/raytro-64k, report sizes
  --payload ELF    pack this x86-64 ELF instead of building intro64k (no breakdown)
  test             dist, windows (if its target and MinGW are installed), then
                   cargo test --release --workspace; fails if dist or the tests do
  lint             clippy, warnings as errors, on the workspace, intro64k and the stub;
                   and no module cycle in any crate
  windows          cross-build the player for Windows: target/x86_64-pc-windows-gnu/release/raytro.exe
  cm-search [ELF]  search the packer's contexts for intro64k (or ELF): slow, prints each round";

fn main() -> ExitCode {
    let args: Vec<OsString> = std::env::args_os().skip(1).collect();
    let result = match args.first().and_then(|a| a.to_str()) {
        Some("dist") => match &args[1..] {
            [] => dist(None),
            [flag, path] if flag == "--payload" => dist(Some(PathBuf::from(path))),
            _ => Err(format!("bad arguments to dist\n{USAGE}")),
        },
        Some("test") if args.len() == 1 => test(),
        Some("test") => Err(format!("test takes no arguments\n{USAGE}")),
        Some("lint") if args.len() == 1 => lint(),
        Some("lint") => Err(format!("lint takes no arguments\n{USAGE}")),
        Some("windows") if args.len() == 1 => windows::build(&root()).map(|_| ()),
        Some("windows") => Err(format!("windows takes no arguments\n{USAGE}")),
        Some("cm-search") => cm_search(&args[1..]),
        Some("help" | "--help" | "-h") => {
            println!("{USAGE}");
            Ok(())
        }
        _ => Err(format!("expected a task\n{USAGE}")),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("xtask: {e}");
            ExitCode::FAILURE
        }
    }
}

/// `cm-search [ELF]`: the greedy context search behind [`cm::CONTEXTS`].
fn cm_search(args: &[OsString]) -> Result<(), String> {
    let path = match args {
        [] => build_presenter(&root(), &root().join("target"), true)?,
        [path] => PathBuf::from(path),
        _ => return Err(format!("cm-search takes at most one ELF\n{USAGE}")),
    };
    let (image, code) = pack::image(&read(&path)?)?;
    cm::search(&pack::filtered(&image, &Some(code)));
    Ok(())
}

/// The repository's root directory.
pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("xtask lives in the repository").to_path_buf()
}

fn cargo() -> Command {
    Command::new(std::env::var_os("CARGO").unwrap_or("cargo".into()))
}

fn read(path: &Path) -> Result<Vec<u8>, String> {
    std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))
}

/// Builds the presenter (`cargo build --release --manifest-path
/// intro64k/Cargo.toml`) into `target_dir`; `strip: false` keeps the
/// symbols for the breakdown.
fn build_presenter(root: &Path, target_dir: &Path, strip: bool) -> Result<PathBuf, String> {
    let mut cmd = cargo();
    cmd.current_dir(root)
        .args(["build", "--release", "--manifest-path", "intro64k/Cargo.toml"])
        .env("CARGO_TARGET_DIR", target_dir);
    if !strip {
        cmd.env("CARGO_PROFILE_RELEASE_STRIP", "false");
    }
    let status = cmd.status().map_err(|e| format!("cannot run cargo: {e}"))?;
    if !status.success() {
        return Err("building intro64k failed".into());
    }
    Ok(target_dir.join("release/raytro-64k"))
}

fn dist(payload_path: Option<PathBuf>) -> Result<(), String> {
    let root = root();
    let out_dir = root.join("target/dist");
    let from_presenter = payload_path.is_none();
    let payload_path = match payload_path {
        Some(p) => p,
        None => build_presenter(&root, &root.join("target"), true)?,
    };
    let payload = read(&payload_path)?;
    elf::Elf::parse(&payload).map_err(|e| format!("{}: {e}", payload_path.display()))?;
    let (image, code) = pack::image(&payload)?;
    let (exe, packed, tried) = smallest_file(&root, &out_dir, &image, code.clone())?;
    let exe_path = out_dir.join("raytro-64k");
    write_executable(&exe_path, &exe)?;

    // The twin build for the breakdown comes first, so the report below
    // is not interleaved with cargo's progress.
    let symbols = if from_presenter { Some(build_presenter(&root, &out_dir.join("symbols"), false)?) } else { None };
    report_packing(&payload_path, &payload, &image, code, &packed, exe.len())?;
    for (filter, stream, file) in &tried {
        let g = breakdown::grouped;
        println!("  tried {filter}: stream {}, file {}", g(*stream), g(*file));
    }
    let size = exe.len();
    println!("{}: {} bytes", exe_path.strip_prefix(&root).unwrap_or(&exe_path).display(), breakdown::grouped(size));
    if size <= BUDGET {
        println!("budget left: {} of {} bytes", breakdown::grouped(BUDGET - size), breakdown::grouped(BUDGET));
    }
    println!();
    if let Some(symbols) = symbols {
        report_breakdown(&root, &payload, &image, &symbols, &packed, size)?;
    }
    if size > BUDGET {
        let (size, over, budget) = (breakdown::grouped(size), breakdown::grouped(size - BUDGET), breakdown::grouped(BUDGET));
        return Err(format!("{} is {size} bytes, {over} over the {budget}-byte budget", exe_path.display()));
    }
    Ok(())
}

/// A packing tried: its filter, stream and file sizes.
type Tried = (String, usize, usize);

/// Packs `image` every candidate way, builds a stub around each, and
/// returns the smallest executable with its packing, and what was tried.
fn smallest_file(root: &Path, out_dir: &Path, image: &[u8], code: std::ops::Range<usize>) -> Result<(Vec<u8>, pack::Packed, Vec<Tried>), String> {
    let mut best: Option<(Vec<u8>, pack::Packed)> = None;
    let mut tried = Vec::new();
    for packed in pack::candidates(image, code)? {
        let dir = if packed.method.branches.is_some() { "filtered" } else { "plain" };
        let exe = pack::build_stub(root, &out_dir.join("stub").join(dir), &packed, image.len())?;
        let filter = if packed.method.branches.is_some() { "with the branch filter" } else { "without the branch filter" };
        tried.push((filter.to_string(), packed.data.len(), exe.len()));
        if best.as_ref().is_none_or(|(b, _)| exe.len() < b.len()) {
            best = Some((exe, packed));
        }
    }
    let (exe, packed) = best.ok_or("no packing method")?;
    Ok((exe, packed, tried))
}

/// The packing against its references, in one table: the ELF, `xz -9e` of
/// it (when xz is installed), the best LZMA stream (what the stub used
/// before), the context-mixing stream, the stub and the file.
fn report_packing(path: &Path, elf: &[u8], image: &[u8], code: std::ops::Range<usize>, packed: &pack::Packed, file: usize) -> Result<(), String> {
    let g = breakdown::grouped;
    println!("packing {}", path.display());
    println!("  ELF (stripped)          {:>8}", g(elf.len()));
    let xz = Command::new("xz").args(["-9e", "-k", "-c"]).arg(path).output();
    let xz = match xz {
        Ok(out) if out.status.success() => {
            println!("  xz -9e of the ELF       {:>8}", g(out.stdout.len()));
            Some(out.stdout.len())
        }
        Ok(out) => return Err(format!("xz -9e failed: {}", String::from_utf8_lossy(&out.stderr).trim())),
        Err(_) => {
            println!("  xz -9e of the ELF       skipped: xz is not on this machine");
            None
        }
    };
    let (lzma, how) = lzma::best(image, code)?;
    println!("  LZMA stream (before)    {:>8}  ({how})", g(lzma));
    println!("  packed image            {:>8}  (the ELF without section headers)", g(image.len()));
    println!("  CM stream               {:>8}  ({})", g(packed.data.len()), packed.method.describe());
    println!("  unpacker stub           {:>8}", g(file - packed.data.len()));
    match xz {
        Some(xz) => println!("  file                    {:>8}  = {:.3} x xz -9e", g(file), file as f64 / xz as f64),
        None => println!("  file                    {:>8}", g(file)),
    }
    Ok(())
}

/// Where the bytes go, by part (see breakdown.rs).
fn report_breakdown(root: &Path, payload: &[u8], image: &[u8], symbols: &Path, packed: &pack::Packed, size: usize) -> Result<(), String> {
    if !similar_segments(payload, &read(symbols)?) {
        println!("note: the symbol build differs from the packed one by over 1% (sources changed?)");
    }
    let timelines = texts(root, "timeline");
    let songs = texts(root, "song");
    let mut parts = breakdown::measure(payload, symbols, &timelines, &songs)?;
    // The dropped section headers were counted with the ELF headers.
    let dropped = payload.len() - image.len();
    parts.entry(breakdown::Part::Headers).and_modify(|n| *n -= dropped.min(*n));
    // The song is a table of mostly zeros: the overall ratio would
    // overstate it several times, so its packed cost is measured.
    let mut measured = std::collections::BTreeMap::new();
    if let Some(r) = breakdown::symbol_bytes(payload, symbols, "raytro_64k::sound::SONG")? {
        let mut without = image.to_vec();
        let n = without.len();
        without[r.start.min(n)..r.end.min(n)].fill(0);
        let less = pack::pack_with(&without, &packed.method);
        measured.insert(breakdown::Part::SongData, packed.data.len().saturating_sub(less.data.len()));
    }
    print!("{}", breakdown::table(&parts, &measured, image.len(), packed.data.len(), size));
    println!("(the {} bytes of section headers after the segments are not packed)", breakdown::grouped(dropped));
    Ok(())
}

/// The 64 KiB build, then every workspace test. The tests run even when the
/// build fails (say, over budget), so one run reports both.
fn test() -> Result<(), String> {
    let built = dist(None);
    if let Err(e) = &built {
        eprintln!("xtask: {e}");
    }
    // raytro.exe for the Windows tests, where its target and linker are
    // installed; without them those tests skip (or fail, in CI).
    if let Err(e) = windows::build(&root()) {
        eprintln!("xtask: no raytro.exe for the Windows tests: {e}");
    }
    let status = cargo()
        .current_dir(root())
        .args(["test", "--release", "--workspace"])
        .status()
        .map_err(|e| format!("cannot run cargo: {e}"))?;
    match (built.is_ok(), status.success()) {
        (true, true) => Ok(()),
        (false, true) => Err("the tests passed, but the 64 KiB build failed (see above)".into()),
        (true, false) => Err("tests failed".into()),
        (false, false) => Err("the 64 KiB build and the tests failed".into()),
    }
}

/// Clippy with warnings as errors (undocumented `unsafe` blocks included)
/// on every target of the three workspaces: the root one, the presenter and
/// the unpacker stub. All three run, so one pass reports every warning.
fn lint() -> Result<(), String> {
    let root = root();
    let lint_dir = root.join("target/lint");
    std::fs::create_dir_all(&lint_dir).map_err(|e| format!("{}: {e}", lint_dir.display()))?;
    // The stub's build script bakes a packed intro in; an empty one is
    // enough to check its code.
    let payload = lint_dir.join("payload.cm");
    if !payload.exists() {
        std::fs::write(&payload, b"").map_err(|e| format!("{}: {e}", payload.display()))?;
    }
    let clippy = |manifest: &str, extra: &[&str], env: &[(&str, &std::ffi::OsStr)]| -> Result<bool, String> {
        let mut cmd = cargo();
        cmd.current_dir(&root).args(["clippy", "--quiet", "--manifest-path", manifest, "--all-targets"]).args(extra);
        cmd.args(["--", "-D", "warnings", "-W", "clippy::undocumented_unsafe_blocks"]);
        // The root workspace's own target directory, so the three share
        // their dependencies' check builds.
        cmd.env("CARGO_TARGET_DIR", root.join("target"));
        for (k, v) in env {
            cmd.env(k, v);
        }
        Ok(cmd.status().map_err(|e| format!("cannot run cargo: {e}"))?.success())
    };
    let workspace = clippy("Cargo.toml", &["--workspace"], &[])?;
    let presenter = clippy("intro64k/Cargo.toml", &[], &[])?;
    let stub = clippy(
        "packer/stub/Cargo.toml",
        &[],
        &[
            ("RAYTRO_PACKED", payload.as_os_str()),
            ("RAYTRO_UNPACKED_LEN", "0".as_ref()),
            ("RAYTRO_MODEL", "20 6 12 0,1 0,1".as_ref()),
            ("RAYTRO_BRANCHES", "none".as_ref()),
        ],
    )?;
    let failed: Vec<&str> = [(workspace, "the workspace"), (presenter, "intro64k"), (stub, "packer/stub")]
        .into_iter()
        .filter_map(|(ok, name)| (!ok).then_some(name))
        .collect();
    // No module imports another that imports it back, in any crate.
    let cycles = cycles::check(&root);
    match (failed.is_empty(), cycles) {
        (true, Ok(())) => Ok(()),
        (true, Err(e)) => Err(e),
        (false, cycles) => Err(format!("clippy found warnings in {}{}", failed.join(", "), cycles.err().map_or(String::new(), |e| format!("; {e}")))),
    }
}

/// Whether two ELF files load about as many bytes. A stripped build and
/// its unstripped twin are not byte-identical (keeping the symbols moves
/// code by a few dozen bytes), but close.
fn similar_segments(a: &[u8], b: &[u8]) -> bool {
    let loaded = |bytes: &[u8]| -> Option<usize> {
        Some(elf::Elf::parse(bytes).ok()?.loads().ok()?.iter().map(|r| r.len()).sum())
    };
    matches!((loaded(a), loaded(b)), (Some(x), Some(y)) if x.abs_diff(y) * 100 <= x)
}

/// The texts of one kind the presenter may embed: `*.EXTENSION` in assets/
/// and intro64k/ (the breakdown finds which one is in the file).
fn texts(root: &Path, extension: &str) -> Vec<Vec<u8>> {
    let mut texts = Vec::new();
    let mut dirs = vec![root.join("assets"), root.join("intro64k")];
    while let Some(dir) = dirs.pop() {
        let Ok(entries) = std::fs::read_dir(&dir) else { continue };
        for path in entries.flatten().map(|e| e.path()) {
            if path.is_dir() && !path.ends_with("target") {
                dirs.push(path);
            } else if path.extension().is_some_and(|e| e == extension) {
                let Ok(text) = std::fs::read(&path) else { continue };
                // The 64k build carries its timeline minified (intro64k/build.rs).
                if extension == "timeline" {
                    texts.push(minify::minify(&String::from_utf8_lossy(&text)).into_bytes());
                }
                texts.push(text);
            }
        }
    }
    texts
}

/// Writes an executable file (mode 755) by replacing `path` atomically.
pub fn write_executable(path: &Path, bytes: &[u8]) -> Result<(), String> {
    use std::os::unix::fs::PermissionsExt;
    let err = |e: std::io::Error| format!("{}: {e}", path.display());
    // Replace rather than overwrite: a running copy keeps its own inode.
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, bytes).map_err(err)?;
    std::fs::set_permissions(&tmp, std::fs::Permissions::from_mode(0o755)).map_err(err)?;
    std::fs::rename(&tmp, path).map_err(err)
}

#[cfg(test)]
mod tests {
    use super::minify::minify;
    use raytro_engine::timeline::Timeline;

    #[test]
    fn the_minified_intro_is_the_same_timeline() {
        let src = include_str!("../../assets/intro.timeline");
        let small = minify(src);
        let parse = |s: &str| Timeline::parse(s).unwrap_or_else(|e| panic!("line {}: {}", e.line, e.message));
        assert_eq!(format!("{:?}", parse(&small)), format!("{:?}", parse(src)), "minifying changed the timeline");
        assert!(small.len() * 10 < src.len() * 9, "{} of {} bytes: the comments are still there?", small.len(), src.len());
    }

    #[test]
    fn words_are_cut_as_the_tokenizer_cuts_them() {
        let src = "  # a comment\n\ttext \"a  # b\"  1\t 2 # c\n\n  x#y z\n\"p\"q\n\"open  end";
        assert_eq!(minify(src), "text \"a  # b\" 1 2\nx\n\"p\" q\n\"open  end\n");
    }
}
