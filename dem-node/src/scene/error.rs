//! The error a bad scene produces, and the line a dotted key is on.

/// A bad scene: which file, which key, on which line (when it can be found), and why.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneError {
    /// The scene file.
    pub file: String,
    /// The dotted key at fault, e.g. `particles[0].diameter`.
    pub key: String,
    /// Its line in the file, when it can be found.
    pub line: Option<usize>,
    /// What is wrong and what is allowed.
    pub message: String,
}

impl std::fmt::Display for SceneError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.line {
            Some(l) => write!(f, "{}:{}: `{}`: {}", self.file, l, self.key, self.message),
            None => write!(f, "{}: `{}`: {}", self.file, self.key, self.message),
        }
    }
}

impl std::error::Error for SceneError {}

/// Best-effort line of a dotted key such as `particles[1].release.bulk_volume`:
/// the n-th `[[particles]]` (or `[particles]`) table, then the first line in it that assigns
/// the last key (or, for a table key, its header).
pub fn locate_key(source: &str, key: &str) -> Option<usize> {
    let mut parts: Vec<(&str, Option<usize>)> = Vec::new();
    for seg in key.split('.') {
        match seg.find('[') {
            Some(b) => {
                let idx = seg[b + 1..].trim_end_matches(']').parse().ok();
                parts.push((&seg[..b], idx));
            }
            None => parts.push((seg, None)),
        }
    }
    let (table, index) = *parts.first()?;
    let leaf = parts.last()?.0;
    let lines: Vec<&str> = source.lines().collect();
    let mut start = None;
    let mut seen = 0usize;
    for (n, l) in lines.iter().enumerate() {
        let t = l.trim();
        if t == format!("[[{table}]]") || t == format!("[{table}]") {
            if index.is_none_or(|i| i == seen) {
                start = Some(n);
                break;
            }
            seen += 1;
        }
    }
    let start = start?;
    if parts.len() == 1 {
        return Some(start + 1);
    }
    for (n, l) in lines.iter().enumerate().skip(start + 1) {
        let t = l.trim_start();
        if t.starts_with('[') && !t.starts_with("[ ") {
            break;
        }
        let is_assign = |s: &str| {
            s.find(leaf).is_some_and(|p| {
                let before_ok = p == 0
                    || !s.as_bytes()[p - 1].is_ascii_alphanumeric() && s.as_bytes()[p - 1] != b'_';
                let rest = s[p + leaf.len()..].trim_start();
                before_ok && rest.starts_with('=')
            })
        };
        if is_assign(t) {
            return Some(n + 1);
        }
    }
    Some(start + 1)
}

/// The dotted key assigned on line `line` (1-based) of `source`, with its table:
/// `run.duration` for `duration = "0.01"` under `[run]` (issue 14: type errors named the
/// line but not the key). `None` when the line assigns nothing.
pub fn key_at_line(source: &str, line: usize) -> Option<String> {
    let lines: Vec<&str> = source.lines().collect();
    let text = lines.get(line.checked_sub(1)?)?.trim();
    let (name, _) = text.split_once('=')?;
    let name = name.trim();
    if name.is_empty() || name.starts_with('[') || name.starts_with('#') {
        return None;
    }
    let table = lines[..line - 1]
        .iter()
        .rev()
        .map(|l| l.trim())
        .find(|l| l.starts_with('['))
        .map(|l| l.trim_matches(|c| c == '[' || c == ']').trim().to_string());
    Some(match table {
        Some(t) if !t.is_empty() => format!("{t}.{name}"),
        _ => name.to_string(),
    })
}
