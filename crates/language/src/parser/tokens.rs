//! Tokens: lower-cased words grouped into comma segments and sentences.

/// Sentences → segments (split at commas) → words.
pub(super) fn tokenize(text: &str) -> Vec<Vec<Vec<String>>> {
    let mut sentences: Vec<Vec<Vec<String>>> = vec![vec![vec![]]];
    let mut word = String::new();
    let flush = |word: &mut String, sentences: &mut Vec<Vec<Vec<String>>>| {
        if !word.is_empty() {
            let w = std::mem::take(word);
            let seg = sentences.last_mut().and_then(|s| s.last_mut());
            if let Some(seg) = seg {
                // split hyphenated words unless the whole is meaningful
                if w.contains('-')
                    && !matches!(
                        w.as_str(),
                        "u-turn" | "l-shaped" | "u-shaped" | "left-hand" | "right-hand"
                    )
                {
                    seg.extend(w.split('-').filter(|p| !p.is_empty()).map(str::to_string));
                } else {
                    seg.push(w);
                }
            }
        }
    };
    for c in text.chars() {
        match c {
            '.' | ';' | '!' | '?' | ':' | '\n' | '\r' => {
                flush(&mut word, &mut sentences);
                sentences.push(vec![vec![]]);
            }
            ',' => {
                flush(&mut word, &mut sentences);
                if let Some(s) = sentences.last_mut() {
                    s.push(vec![]);
                }
            }
            '\'' | '\u{2019}' | '\u{2018}' | '`' => {}
            // letters without a lower-case form (e.g. mathematical capitals) are dropped
            c if c.is_alphanumeric() || c == '-' => {
                word.extend(c.to_lowercase().filter(|l| !l.is_uppercase()))
            }
            _ => flush(&mut word, &mut sentences),
        }
    }
    flush(&mut word, &mut sentences);
    sentences
}
