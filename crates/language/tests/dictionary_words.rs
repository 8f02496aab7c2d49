//! Spelling correction never turns an English word into another word (issue 14): every word of
//! Debian's `wamerican` list is checked against `Lexicon::correct_typo`.
//!
//! The list is read from `$NLSLAM_WORDLIST`, else `/usr/share/dict/american-english`
//! (`apt-get install wamerican`), else `~/.cache/nlslam/wamerican/usr/share/dict/american-english`
//! (where `tools/fetch-wordlist.sh`, the README's set-up step, unpacks the package without root).
//! Without it the test fails: the guarantee is only as good as the list it is checked on.

use nlslam_language::lexicon::Lexicon;

fn word_list() -> String {
    const SYSTEM: &str = "/usr/share/dict/american-english";
    let cached = std::env::var("HOME")
        .map(|h| format!("{h}/.cache/nlslam/wamerican{SYSTEM}"))
        .unwrap_or_default();
    let path = std::env::var("NLSLAM_WORDLIST").unwrap_or_else(|_| {
        if std::path::Path::new(SYSTEM).exists() || cached.is_empty() {
            SYSTEM.to_string()
        } else {
            cached
        }
    });
    std::fs::read_to_string(&path).unwrap_or_else(|e| {
        panic!(
            "{path}: {e}: the wamerican word list is needed (tools/fetch-wordlist.sh, apt-get install wamerican, or set NLSLAM_WORDLIST)"
        )
    })
}

#[test]
fn no_word_of_wamerican_is_corrected_into_another_word() {
    let lex = Lexicon::builtin();
    let text = word_list();
    let mut checked = 0usize;
    let mut bad = Vec::new();
    for line in text.lines() {
        // as the parser's tokenizer sees it: lower case, apostrophes dropped
        let w: String = line
            .trim()
            .to_lowercase()
            .chars()
            .filter(|c| !matches!(c, '\'' | '\u{2019}'))
            .collect();
        if w.is_empty() {
            continue;
        }
        checked += 1;
        // a lexicon noun (or its plural) is read as itself before any correction
        if lex.noun_or_plural(&w).is_some() {
            continue;
        }
        if let Some(fixed) = lex.correct_typo(&w) {
            bad.push(format!("{w} -> {fixed}"));
        }
    }
    assert!(
        checked > 90_000,
        "only {checked} words: not the wamerican list?"
    );
    assert!(
        bad.is_empty(),
        "{} English words would be corrected (regenerate crates/language/data/dictionary_words.txt with tools/dictionary_words.py): {:?}",
        bad.len(),
        &bad[..bad.len().min(20)]
    );
}
