//! Where the bytes of the 64 KiB executable go.
//!
//! The unpacked ELF is split by symbol: an unstripped build of the same
//! presenter is read with `nm --print-size --demangle` and each symbol is
//! charged to a part by its crate path (the presenter's sound module with
//! the synthesiser and the sound output: what is inlined there is theirs);
//! the built-in song, a static the build script parsed, is its own row;
//! the timeline and song texts are found in the file by their contents; section bytes that no symbol covers go to rows by
//! section (unnamed constants, unwind and dynamic-linking tables), and bytes
//! in no section (headers, padding) to the last. Packed sizes of the
//! parts are estimates: each part's unpacked bytes times the payload's
//! overall compression ratio. Only the unpacker's size is exact.

use crate::elf;
use std::collections::BTreeMap;
use std::ops::Range;
use std::path::Path;
use std::process::Command;

/// The parts of the executable, in table order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Part {
    Engine,
    Font,
    TimelineData,
    /// The synthesiser, the sound output and the presenter's sound module.
    Sound,
    SongData,
    Presenter,
    Runtime,
    /// Section bytes no symbol covers: string literals, tables, constants.
    UnnamedData,
    Unwind,
    DynamicLinking,
    /// ELF and section headers, alignment padding, bytes in no section.
    Headers,
}

impl Part {
    fn label(self) -> &'static str {
        match self {
            Part::Engine => "engine (raytro_engine, lex)",
            Part::Font => "font (raytro_engine::font)",
            Part::TimelineData => "timeline data (text)",
            Part::Sound => "sound (synth, pcm, 64k::sound)",
            Part::SongData => "song data (text or static)",
            Part::Presenter => "presenter (raytro_64k)",
            Part::Runtime => "core, libm, glam, C start-up",
            Part::UnnamedData => "unnamed constants",
            Part::Unwind => "unwind tables (.eh_frame)",
            Part::DynamicLinking => "dynamic linking tables",
            Part::Headers => "ELF headers, padding",
        }
    }
}

/// The crate a demangled symbol's code comes from: its leading path, or for
/// `<T as Trait>::f` the crate of `T` (of `Trait` if `T` is a primitive);
/// empty for C-level names.
fn crate_of(symbol: &str) -> &str {
    let s = symbol.trim_start_matches(['<', '&', '[', '*', ' ']);
    let s = s.strip_prefix("const ").or_else(|| s.strip_prefix("mut ")).unwrap_or(s);
    let ident = s.split(|c: char| !(c.is_alphanumeric() || c == '_')).next().unwrap_or("");
    if s[ident.len()..].starts_with("::") {
        ident
    } else if let Some(i) = s.find(" as ") {
        crate_of(&s[i + 4..])
    } else {
        ""
    }
}

/// Which part a demangled symbol belongs to.
pub fn part_of(symbol: &str) -> Part {
    match crate_of(symbol) {
        "raytro_engine" if symbol.trim_start_matches('<').starts_with("raytro_engine::font::") => Part::Font,
        // The number lexer is the timeline parser's.
        "raytro_engine" | "raytro_lex" => Part::Engine,
        "raytro_synth" | "raytro_pcm" => Part::Sound,
        // The song parsed at build time: data, not the synthesiser.
        "raytro_64k" if symbol == "raytro_64k::sound::SONG" => Part::SongData,
        "raytro_64k" if symbol.trim_start_matches('<').starts_with("raytro_64k::sound::") => Part::Sound,
        // With LTO the presenter's `main` holds its inlined start-up code.
        "raytro_64k" => Part::Presenter,
        "" if symbol == "main" => Part::Presenter,
        _ => Part::Runtime,
    }
}

/// Where a section's bytes that no symbol covers belong, by its name.
fn unnamed_part(section: &str) -> Part {
    const DYNAMIC: [&str; 12] = [
        ".interp", ".dynsym", ".dynstr", ".gnu.hash", ".hash", ".gnu.version", ".rela", ".dynamic", ".got", ".plt",
        ".init", ".fini",
    ];
    if section.starts_with(".eh_frame") || section == ".gcc_except_table" {
        Part::Unwind
    } else if DYNAMIC.iter().any(|d| section.starts_with(d)) {
        Part::DynamicLinking
    } else if section.starts_with(".rodata") || section.starts_with(".data") {
        Part::UnnamedData
    } else {
        Part::Headers
    }
}

/// Bytes per part of the stripped `payload`, measured on its unstripped
/// twin `symbols` (same layout); `timelines` and `songs` are the texts it
/// may embed. The parts add up to the payload's size.
pub fn measure(payload: &[u8], symbols: &Path, timelines: &[Vec<u8>], songs: &[Vec<u8>]) -> Result<BTreeMap<Part, usize>, String> {
    let out = Command::new("nm")
        .args(["--print-size", "--defined-only", "--demangle"])
        .arg(symbols)
        .output()
        .map_err(|e| format!("cannot run nm (binutils): {e}"))?;
    if !out.status.success() {
        return Err(format!("nm {}: {}", symbols.display(), String::from_utf8_lossy(&out.stderr).trim()));
    }
    // Aliases share an address: keep the largest symbol there.
    let mut by_address: BTreeMap<u64, (u64, Part)> = BTreeMap::new();
    for line in String::from_utf8_lossy(&out.stdout).lines() {
        // "address size type name"; symbols without a size are skipped.
        let mut f = line.splitn(4, ' ');
        let (Some(addr), Some(size), Some(_kind), Some(name)) = (f.next(), f.next(), f.next(), f.next()) else {
            continue;
        };
        let (Ok(addr), Ok(size)) = (u64::from_str_radix(addr, 16), u64::from_str_radix(size, 16)) else {
            continue;
        };
        let entry = by_address.entry(addr).or_insert((size, part_of(name)));
        if size > entry.0 {
            *entry = (size, part_of(name));
        }
    }
    let mut parts = BTreeMap::new();
    let mut in_sections = 0;
    for section in elf::Elf::parse(payload)?.sections()? {
        let len = section.file.len() as u64;
        if len == 0 {
            continue; // NOBITS (.bss) takes no file bytes
        }
        let mut covered = 0;
        // Sections that are not loaded have address 0 and no symbols.
        let loaded = if section.addr == 0 { 0..0 } else { section.addr..section.addr + len };
        for (_, &(size, part)) in by_address.range(loaded) {
            let size = size.min(len - covered);
            *parts.entry(part).or_insert(0) += size as usize;
            covered += size;
        }
        *parts.entry(unnamed_part(&section.name)).or_insert(0) += (len - covered) as usize;
        in_sections += len as usize;
    }
    // The timeline and song texts are unnamed constants; count them on their own.
    for (texts, part) in [(timelines, Part::TimelineData), (songs, Part::SongData)] {
        let found = texts.iter().filter(|t| !t.is_empty() && payload.windows(t.len()).any(|w| w == &t[..])).map(Vec::len).max().unwrap_or(0);
        let unnamed = parts.entry(Part::UnnamedData).or_insert(0);
        let found = found.min(*unnamed);
        *unnamed -= found;
        *parts.entry(part).or_insert(0) += found;
    }
    *parts.entry(Part::Headers).or_insert(0) += payload.len().saturating_sub(in_sections);
    parts.retain(|_, n| *n > 0);
    Ok(parts)
}

/// The file bytes of the symbol `name` in `payload`, located on its
/// unstripped twin `symbols` (same layout), if it is there.
pub fn symbol_bytes(payload: &[u8], symbols: &Path, name: &str) -> Result<Option<Range<usize>>, String> {
    let out = Command::new("nm")
        .args(["--print-size", "--defined-only", "--demangle"])
        .arg(symbols)
        .output()
        .map_err(|e| format!("cannot run nm (binutils): {e}"))?;
    let found = String::from_utf8_lossy(&out.stdout).lines().find_map(|line| {
        let f: Vec<&str> = line.splitn(4, ' ').collect();
        (f.len() == 4 && f[3] == name).then(|| Some((u64::from_str_radix(f[0], 16).ok()?, u64::from_str_radix(f[1], 16).ok()?)))?
    });
    let Some((addr, size)) = found else { return Ok(None) };
    Ok(elf::Elf::parse(payload)?.sections()?.into_iter().find_map(|s| {
        let end = s.addr + s.file.len() as u64;
        (s.addr != 0 && s.addr <= addr && addr + size <= end).then(|| {
            let start = s.file.start + (addr - s.addr) as usize;
            start..start + size as usize
        })
    }))
}

/// Thousands separators, as in the budget of 65,536.
pub fn grouped(n: usize) -> String {
    let s = n.to_string();
    let mut out = String::new();
    for (i, c) in s.chars().enumerate() {
        if i > 0 && (s.len() - i).is_multiple_of(3) {
            out.push(',');
        }
        out.push(c);
    }
    out
}

/// The table: unpacked and (estimated) packed bytes per part, the exact
/// unpacker size and the total, which is the file's size.
/// `measured` holds the parts whose packed size was measured, not estimated.
pub fn table(parts: &BTreeMap<Part, usize>, measured: &BTreeMap<Part, usize>, unpacked: usize, packed_payload: usize, file: usize) -> String {
    let ratio = packed_payload as f64 / unpacked.max(1) as f64;
    let mut rows: Vec<(String, String, String)> = parts
        .iter()
        .map(|(p, &n)| {
            let packed = measured.get(p).map_or_else(|| format!("~{}", grouped((n as f64 * ratio).round() as usize)), |&m| format!("={}", grouped(m)));
            (p.label().to_string(), grouped(n), packed)
        })
        .collect();
    rows.push(("unpacker (stub, exact)".into(), "-".into(), grouped(file - packed_payload)));
    rows.push(("total".into(), grouped(unpacked), grouped(file)));
    let mut s = format!("{:<30} {:>10} {:>10}\n", "part", "unpacked", "packed");
    for (label, u, p) in rows {
        s += &format!("{label:<30} {u:>10} {p:>10}\n");
    }
    s += &format!(
        "~ estimate: a part's unpacked bytes x the overall ratio {:.1}% (payload {} -> {} bytes)\n",
        ratio * 100.0,
        grouped(unpacked),
        grouped(packed_payload)
    );
    if !measured.is_empty() {
        s += "= measured: the packed payload less the same payload packed with that part's bytes zeroed\n";
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn symbols_go_to_their_crate() {
        assert_eq!(part_of("raytro_engine::subdivision::render_band_in<raytro_engine::simd::sse::Sse>"), Part::Engine);
        assert_eq!(part_of("raytro_engine::font::GLYPHS"), Part::Font);
        assert_eq!(part_of("<raytro_engine::timeline::Timeline as core::fmt::Debug>::fmt"), Part::Engine);
        assert_eq!(part_of("raytro_64k::present"), Part::Presenter);
        assert_eq!(part_of("raytro_lex::decimal"), Part::Engine);
        assert_eq!(part_of("raytro_synth::Synth::render"), Part::Sound);
        assert_eq!(part_of("raytro_pcm::Pcm::write"), Part::Sound);
        assert_eq!(part_of("raytro_64k::sound::writer"), Part::Sound);
        assert_eq!(part_of("raytro_64k::sound::SONG"), Part::SongData);
        assert_eq!(part_of("<raytro_synth::dsp::Voice as core::clone::Clone>::clone"), Part::Sound);
        assert_eq!(part_of("<raytro_64k::x11::Window as core::ops::drop::Drop>::drop"), Part::Presenter);
        assert_eq!(part_of("main"), Part::Presenter);
        assert_eq!(part_of("core::fmt::write"), Part::Runtime);
        assert_eq!(part_of("<f32 as core::str::traits::FromStr>::from_str"), Part::Runtime);
        assert_eq!(part_of("<&[raytro_engine::shapes::Sphere] as core::fmt::Debug>::fmt"), Part::Engine);
        assert_eq!(part_of("core::ptr::drop_in_place<raytro_64k::Window>"), Part::Runtime);
        assert_eq!(part_of("libm::math::rem_pio2f::rem_pio2f"), Part::Runtime);
        assert_eq!(part_of("memcpy"), Part::Runtime);
    }

    #[test]
    fn grouping() {
        assert_eq!(grouped(0), "0");
        assert_eq!(grouped(999), "999");
        assert_eq!(grouped(65536), "65,536");
        assert_eq!(grouped(1234567), "1,234,567");
    }

    #[test]
    fn parts_add_up_to_the_file() {
        // The test binary is unstripped: measure it against itself.
        let exe = std::env::current_exe().unwrap();
        let bytes = std::fs::read(&exe).unwrap();
        let needle = b"parts_add_up_to_the_file".to_vec();
        let song = b"symbols_go_to_their_crate".to_vec();
        let parts = measure(&bytes, &exe, &[needle.clone(), b"not in the file \x01\x02".to_vec()], std::slice::from_ref(&song)).unwrap();
        assert_eq!(parts.values().sum::<usize>(), bytes.len());
        assert_eq!(parts[&Part::TimelineData], needle.len());
        assert_eq!(parts[&Part::SongData], song.len());
        assert!(parts[&Part::Runtime] > 10_000, "{parts:?}");
        assert!(parts[&Part::DynamicLinking] > 100, "{parts:?}");
        assert!(parts[&Part::Unwind] > 1000, "{parts:?}");
        let table = table(&parts, &BTreeMap::new(), bytes.len(), bytes.len() / 4, bytes.len() / 4 + 1000);
        assert!(table.contains("unpacker (stub, exact)") && table.contains(" 1,000\n"), "{table}");
    }
}
