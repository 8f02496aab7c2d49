//! The closed word classes the parser reads by name: determiners, ordinals, pronouns,
//! subordinators, side words, function words and door-like nouns. Verbs are in
//! [`super::verbs`], prepositions in [`super::prepositions`]; nouns and attributes are in
//! `data/lexicon.toml` ([`crate::lexicon`]).

use super::verbs::verb_class;

pub(super) const DETERMINERS: &[&str] = &[
    "the", "a", "an", "your", "this", "that", "these", "those", "another", "some", "each", "any",
    "its", "their", "one", "two", "three", "four", "five", "six", "several", "both", "all", "my",
    "our",
];
pub(super) const ORDINALS: &[(&str, u32)] = &[
    ("first", 1),
    ("1st", 1),
    ("second", 2),
    ("2nd", 2),
    ("third", 3),
    ("3rd", 3),
    ("fourth", 4),
    ("4th", 4),
    ("fifth", 5),
    ("5th", 5),
    ("sixth", 6),
    ("6th", 6),
    ("seventh", 7),
    ("7th", 7),
    ("eighth", 8),
    ("8th", 8),
    ("ninth", 9),
    ("9th", 9),
    ("tenth", 10),
    ("10th", 10),
];
pub(super) const PRONOUNS: &[&str] = &["it", "them"];
pub(super) const SUBORDINATORS: &[&str] = &[
    "until", "till", "til", "untill", "once", "when", "whenever", "after", "before", "upon",
];

/// Side of the robot.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Side {
    Left,
    Right,
}

pub(super) fn side_word(w: &str) -> Option<Side> {
    match w {
        "left" | "lefthand" | "left-hand" | "leftmost" => Some(Side::Left),
        "right" | "righthand" | "right-hand" | "rightmost" => Some(Side::Right),
        _ => None,
    }
}

/// Words that are never part of a noun phrase.
pub(super) fn is_function_word(w: &str) -> bool {
    matches!(
        w,
        "and"
            | "or"
            | "then"
            | "but"
            | "so"
            | "you"
            | "youre"
            | "youll"
            | "youve"
            | "will"
            | "would"
            | "should"
            | "can"
            | "could"
            | "must"
            | "be"
            | "is"
            | "are"
            | "was"
            | "were"
            | "been"
            | "being"
            | "am"
            | "there"
            | "theres"
            | "here"
            | "which"
            | "who"
            | "where"
            | "whose"
            | "what"
            | "if"
            | "as"
            | "soon"
            | "just"
            | "slightly"
            | "slight"
            | "sharp"
            | "hard"
            | "immediately"
            | "directly"
            | "again"
            | "back"
            | "straight"
            | "forward"
            | "forwards"
            | "ahead"
            | "onward"
            | "onwards"
            | "left"
            | "right"
            | "around"
            | "not"
            | "dont"
            | "do"
            | "does"
            | "very"
            | "about"
            | "approximately"
            | "almost"
            | "also"
            | "now"
            | "please"
            | "carefully"
            | "quickly"
            | "slowly"
            | "away"
            | "up"
            | "down"
            | "out"
            | "off"
            | "over"
            | "it"
            | "them"
            | "they"
            | "we"
            | "i"
            | "me"
            | "us"
            | "he"
            | "she"
            | "has"
            | "have"
            | "had"
            | "until"
            | "till"
            | "once"
            | "when"
            | "after"
            | "before"
            | "to"
            | "at"
            | "by"
            | "in"
            | "on"
            | "of"
            | "into"
            | "with"
            | "from"
            | "for"
            | "past"
            | "through"
            | "near"
            | "between"
            | "behind"
            | "towards"
            | "toward"
            | "along"
            | "across"
            | "upon"
            | "facing"
            | "beside"
            | "way"
            | "yourself"
            | "located"
            | "situated"
            | "leading"
            | "leads"
            | "lead"
            | "via"
            | "like"
            | "than"
            | "too"
            | "until_"
            | "within"
            | "without"
            | "under"
            | "above"
            | "below"
            | "beyond"
            | "inside"
            | "outside"
            | "opposite"
            | "against"
            | "thru"
            | "til"
            | "untill"
            | "whenever"
            | "while"
            | "because"
            | "since"
            | "though"
            | "although"
            | "where_"
            | "ll"
            | "re"
            | "ve"
            | "s"
            | "d"
            | "t"
            | "m"
            | "x"
            | "its"
    ) || verb_class(w).is_some()
}

pub(super) fn is_door_like(category: &str) -> bool {
    matches!(
        category,
        "door"
            | "doorway"
            | "double door"
            | "archway"
            | "arch"
            | "opening"
            | "entrance"
            | "gate"
            | "threshold"
            | "door way"
            | "entry"
    ) || category.ends_with(" door")
        || category.ends_with(" doors")
}
