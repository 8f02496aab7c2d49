//! The lexicon and the embedding table cover the world vocabulary
//! (`crates/world/data/vocabulary.json`), the Matterport3D/HM3D categories of
//! `../shared/data/categories/`, and the parser reads every vocabulary phrase back.
//! If the vocabulary grows, extend `data/lexicon.toml` and rerun `tools/embed_phrases.py`.

use nlslam_language::lexicon::{Lexicon, NounKind};
use nlslam_language::{TextEmbeddings, parse};
use std::path::PathBuf;

fn vocabulary() -> serde_json::Value {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../world/data/vocabulary.json");
    serde_json::from_str(
        &std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display())),
    )
    .unwrap()
}

fn strings(v: &serde_json::Value) -> Vec<String> {
    v.as_array()
        .map(|a| {
            a.iter()
                .filter_map(|x| x.as_str().map(str::to_string))
                .collect()
        })
        .unwrap_or_default()
}

#[test]
fn every_vocabulary_category_and_attribute_is_known_and_embedded() {
    let (lex, emb, vocab) = (Lexicon::builtin(), TextEmbeddings::builtin(), vocabulary());
    let mut missing = Vec::new();
    for key in ["colours", "materials", "sizes"] {
        for a in strings(&vocab[key]) {
            if lex.attribute(&a).is_none() {
                missing.push(format!("attribute {a} not in lexicon"));
            }
            if emb.get(&a).is_none() {
                missing.push(format!("attribute {a} not embedded"));
            }
        }
    }
    let cats = vocab["categories"].as_array().unwrap();
    assert!(cats.len() >= 50);
    for c in cats {
        let name = c["name"].as_str().unwrap();
        if lex.noun(name) != Some(NounKind::Landmark) {
            missing.push(format!("category {name} not a landmark noun"));
        }
        if emb.get(name).is_none() {
            missing.push(format!("category {name} not embedded"));
        }
        for key in ["colours", "materials", "sizes"] {
            for a in strings(&c[key]) {
                let phrase = format!("{a} {name}");
                if emb.get(&phrase).is_none() {
                    missing.push(format!("\"{phrase}\" not embedded"));
                }
            }
        }
    }
    assert!(missing.is_empty(), "{}", missing.join("\n"));
}

#[test]
fn the_parser_reads_every_vocabulary_phrase() {
    let vocab = vocabulary();
    for c in vocab["categories"].as_array().unwrap() {
        let name = c["name"].as_str().unwrap();
        let mut attrs = strings(&c["sizes"]);
        attrs.truncate(1);
        attrs.extend(strings(&c["colours"]).into_iter().take(1));
        attrs.extend(strings(&c["materials"]).into_iter().take(1));
        let phrase = if attrs.is_empty() {
            name.to_string()
        } else {
            format!("{} {name}", attrs.join(" "))
        };
        let text = format!("Walk past the {phrase} and stop.");
        let g = parse(&text).unwrap().graph;
        assert_eq!(g.landmarks.len(), 1, "{text}: {g:?}");
        assert_eq!(g.landmarks[0].category, name, "{text}");
        assert_eq!(g.landmarks[0].attributes, attrs, "{text}");
        // plural
        let g = parse(&format!("Go past the {name}s.")).unwrap().graph;
        assert!(
            g.landmarks.first().is_some_and(|l| l.category == name
                || name.ends_with('s')
                || name.ends_with("ch")
                || name.ends_with("sh")),
            "{name}s: {g:?}"
        );
    }
}

#[test]
fn shared_indoor_categories_are_nouns_and_embedded() {
    let p = nlslam_shared_data::path("categories/mp3d_hm3d_category_mappings_top200.txt");
    let text = std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    let (lex, emb) = (Lexicon::builtin(), TextEmbeddings::builtin());
    let mut missing = Vec::new();
    for name in text.lines().map(str::trim).filter(|l| !l.is_empty()) {
        if lex.noun(name).is_none() {
            missing.push(format!("{name}: not a noun"));
        }
        if emb.get(name).is_none() {
            missing.push(format!("{name}: not embedded"));
        }
    }
    assert!(missing.is_empty(), "{}", missing.join("\n"));
}
