/*!
Text files a user hands the program (`--config`, `--params-file`): read within a size bound
(a file that never ends, `/dev/zero`, is refused after it) and refused when nested deeper than a
bound before any parser sees them (YAML parsers take quadratic time on deep nesting: 100,000
levels of `{a: {a: ...}}` took 24 s).
*/

use std::io::Read;
use std::path::Path;

/// Why a text file was refused (each names the file).
#[derive(Debug, thiserror::Error)]
pub enum TextFileError {
    /// It could not be opened or read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// What failed.
        source: std::io::Error,
    },
    /// Larger than the bound.
    #[error("{path}: larger than {max} bytes")]
    TooLarge {
        /// The file.
        path: String,
        /// The bound.
        max: u64,
    },
    /// Not UTF-8.
    #[error("{path}: not UTF-8 text")]
    NotText {
        /// The file.
        path: String,
    },
    /// Nested deeper than the bound.
    #[error("{path}: nested deeper than {max} levels")]
    TooDeep {
        /// The file.
        path: String,
        /// The bound.
        max: usize,
    },
}

/// The text of `path`, at most `max_bytes` long and nested at most `max_depth` levels
/// ([`nesting`]).
pub fn read_bounded(path: &Path, max_bytes: u64, max_depth: usize) -> Result<String, TextFileError> {
    let shown = || path.display().to_string();
    let f = std::fs::File::open(path).map_err(|source| TextFileError::Io { path: shown(), source })?;
    let mut bytes = Vec::new();
    f.take(max_bytes + 1).read_to_end(&mut bytes).map_err(|source| TextFileError::Io { path: shown(), source })?;
    if bytes.len() as u64 > max_bytes {
        return Err(TextFileError::TooLarge { path: shown(), max: max_bytes });
    }
    let text = String::from_utf8(bytes).map_err(|_| TextFileError::NotText { path: shown() })?;
    if nesting(&text) > max_depth {
        return Err(TextFileError::TooDeep { path: shown(), max: max_depth });
    }
    Ok(text)
}

/// How deeply YAML or JSON `text` nests, in one pass: block levels (each deeper indentation, and
/// each leading `- ` of a sequence item) plus the open flow brackets (`[`, `{`). Brackets inside
/// quotes count too: a file that only seems deep is refused, never the other way round.
pub fn nesting(text: &str) -> usize {
    let (mut indents, mut flow, mut deepest) = (Vec::<usize>::new(), 0usize, 0usize);
    for line in text.lines() {
        let body = line.trim_start_matches(' ');
        let block = if flow == 0 && !body.is_empty() && !body.starts_with('#') {
            let indent = line.len() - body.len();
            while indents.last().is_some_and(|&c| c >= indent) {
                indents.pop();
            }
            indents.push(indent);
            let dashes = body.split(' ').take_while(|t| *t == "-").count();
            indents.len() + dashes
        } else {
            indents.len()
        };
        for c in body.chars() {
            match c {
                '[' | '{' => {
                    flow += 1;
                    deepest = deepest.max(block + flow);
                }
                ']' | '}' => flow = flow.saturating_sub(1),
                _ => {}
            }
        }
        deepest = deepest.max(block);
    }
    deepest
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nesting_counts_blocks_sequences_and_brackets() {
        assert_eq!(nesting("dt: 0.1\ngravity: [0, 0, -9.81]\n"), 2);
        assert_eq!(nesting("/**:\n  ros__parameters:\n    a: 1\n    b:\n      c: 2\nnext: 1\n"), 4);
        assert_eq!(nesting("a:\n  - - - x\n"), 5);
        assert_eq!(nesting(&format!("{}{}", "{a: ".repeat(40), "}".repeat(40))), 41);
    }

    #[test]
    fn deep_nesting_is_refused_at_once() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("deep.yaml");
        // 100,000 levels: refused in one linear pass (a YAML parser took 24 s).
        std::fs::write(&p, format!("/**:\n  ros__parameters:\n    x: {}1{}\n", "[".repeat(100_000), "]".repeat(100_000))).unwrap();
        let t0 = std::time::Instant::now();
        let e = read_bounded(&p, 1 << 20, 32).unwrap_err();
        assert!(matches!(e, TextFileError::TooDeep { max: 32, .. }), "{e}");
        assert!(t0.elapsed().as_secs_f64() < 1.0);
        assert!(read_bounded(Path::new("/dev/zero"), 1 << 20, 32).unwrap_err().to_string().contains("larger than"));
    }
}
