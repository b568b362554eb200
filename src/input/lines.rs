//! Reading a script into commands, as `Input::file()` and `Input::parse()`:
//! `&` continuation, triple-quoted blocks spanning lines, `#` comments
//! outside quotes, and splitting into words with quotes removed.

/// One logical line: the 1-based line number it starts on and its text.
#[derive(Clone, Debug, PartialEq)]
pub struct Line {
    pub number: usize,
    pub text: String,
}

fn count_triple(s: &str) -> usize {
    s.matches("\"\"\"").count()
}

/// Split file contents into logical lines.
pub fn logical_lines(src: &str) -> Vec<Line> {
    let mut out = Vec::new();
    let mut buf = String::new();
    let mut start = 0;
    let mut pending = false;
    for (k, raw) in src.split_inclusive('\n').enumerate() {
        if !pending {
            start = k + 1;
        }
        buf.push_str(raw);
        let trimmed = buf.trim_end_matches(|c: char| c.is_ascii_whitespace());
        if let Some(head) = trimmed.strip_suffix('&') {
            // The continuation char and what follows it are replaced by the next line.
            let keep = head.len();
            buf.truncate(keep);
            pending = true;
            continue;
        }
        if count_triple(&buf) % 2 == 1 {
            pending = true;
            continue;
        }
        let text = trimmed.to_string();
        out.push(Line {
            number: start,
            text,
        });
        buf.clear();
        pending = false;
    }
    if pending && !buf.is_empty() {
        out.push(Line {
            number: start,
            text: buf.trim_end().to_string(),
        });
    }
    out
}

/// Remove a `#` comment that is not inside single, double or triple quotes.
pub fn strip_comment(s: &str) -> &str {
    let b = s.as_bytes();
    let mut q = 0u8;
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'#' && q == 0 {
            return &s[..i];
        }
        if q == 0 {
            if b[i..].starts_with(b"\"\"\"") {
                q = 3;
                i += 2;
            } else if b[i] == b'"' {
                q = 2;
            } else if b[i] == b'\'' {
                q = 1;
            }
        } else if q == 3 && b[i..].starts_with(b"\"\"\"") {
            q = 0;
            i += 2;
        } else if (q == 2 && b[i] == b'"') || (q == 1 && b[i] == b'\'') {
            q = 0;
        }
        i += 1;
    }
    s
}

/// Split into words as `Input::nextword`: quotes group words and are
/// removed; a closing quote must be followed by white space.
pub fn split_words(s: &str) -> Result<Vec<String>, String> {
    let mut words = Vec::new();
    let mut rest = s;
    loop {
        rest = rest.trim_start_matches([' ', '\t', '\n', '\x0b', '\x0c', '\r']);
        if rest.is_empty() {
            break;
        }
        let (word, next) = if let Some(r) = rest.strip_prefix("\"\"\"") {
            let end = r.find("\"\"\"").ok_or("Unbalanced quotes in input line")?;
            (&r[..end], &r[end + 3..])
        } else if rest.starts_with('"') || rest.starts_with('\'') {
            let q = rest.chars().next().unwrap();
            let r = &rest[1..];
            let end = r.find(q).ok_or("Unbalanced quotes in input line")?;
            (&r[..end], &r[end + 1..])
        } else {
            let end = rest
                .find(|c: char| c.is_ascii_whitespace())
                .unwrap_or(rest.len());
            (&rest[..end], &rest[end..])
        };
        if let Some(c) = next.chars().next() {
            if !c.is_ascii_whitespace() && !(rest.starts_with(['"', '\''])) {
                // plain words end at white space by construction
            } else if !c.is_ascii_whitespace() {
                return Err("Input line quote not followed by white-space".into());
            }
        }
        words.push(word.to_string());
        rest = next;
    }
    Ok(words)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn continuation_and_comments() {
        let src = "a b &\n  c # note\n\nvariable s string &\n  \"x y &\n  z\"\nlast";
        let l = logical_lines(src);
        assert_eq!(
            l[0],
            Line {
                number: 1,
                text: "a b   c # note".into()
            }
        );
        assert_eq!(l[1].text, "");
        assert_eq!(l[2].number, 4);
        assert_eq!(
            split_words(strip_comment(&l[2].text)).unwrap(),
            vec!["variable", "s", "string", "x y   z"]
        );
        assert_eq!(l[3].text, "last");
        assert_eq!(
            strip_comment("print '# not a comment' # comment"),
            "print '# not a comment' "
        );
    }

    #[test]
    fn triple_quotes_span_lines() {
        let l = logical_lines("print \"\"\"one\ntwo\"\"\"\nnext\n");
        assert_eq!(l[0].text, "print \"\"\"one\ntwo\"\"\"");
        assert_eq!(split_words(&l[0].text).unwrap(), vec!["print", "one\ntwo"]);
        assert_eq!(l[1].text, "next");
    }

    #[test]
    fn quote_errors() {
        assert!(split_words("print \"abc").is_err());
        assert!(split_words("print \"abc\"def").is_err());
    }
}
