//! The timeline as the 64 KiB build carries it: comments, indentation and
//! runs of blanks removed, one command per line as before. The words are
//! cut as the timeline's tokenizer cuts them (engine/src/timeline/parse.rs),
//! so the parser reads the same words. Used by build.rs and, to find the
//! text in the file, by `cargo xtask dist`.

/// `src` with its words one blank apart, no comments and no empty lines.
pub fn minify(src: &str) -> String {
    let mut out = String::with_capacity(src.len());
    for line in src.lines() {
        let mut words = 0;
        let mut rest = line;
        loop {
            rest = rest.trim_start_matches(|c: char| c.is_ascii_whitespace());
            if rest.is_empty() || rest.starts_with('#') {
                break;
            }
            // A quoted word runs to its closing quote (an unterminated one,
            // an error for the parser, to the line's end); any other to a
            // blank or a `#`.
            let end = match rest.strip_prefix('"') {
                Some(quoted) => quoted.find('"').map_or(rest.len(), |i| i + 2),
                None => rest.find(|c: char| c.is_ascii_whitespace() || c == '#').unwrap_or(rest.len()),
            };
            if words > 0 {
                out.push(' ');
            }
            out.push_str(&rest[..end]);
            words += 1;
            rest = &rest[end..];
        }
        if words > 0 {
            out.push('\n');
        }
    }
    out
}
