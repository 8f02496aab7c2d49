//! Action sequences as text.

use crate::error::SimError;
use crate::interface::Action;

/// Parse a whitespace-separated action sequence (`"forward forward turn_left stop"`). Words
/// are case-insensitive; `-` may stand for `_` (`turn-left`). An empty text is an empty
/// sequence.
///
/// ```
/// # use nlslam_sim::{parse_actions, Action};
/// assert_eq!(parse_actions("forward turn_left").unwrap(), [Action::Forward, Action::TurnLeft]);
/// assert!(parse_actions("forward jump").unwrap_err().to_string().contains("`jump`"));
/// ```
pub fn parse_actions(text: &str) -> Result<Vec<Action>, SimError> {
    text.split_whitespace()
        .enumerate()
        .map(
            |(index, word)| match word.to_ascii_lowercase().replace('-', "_").as_str() {
                "forward" | "move_forward" => Ok(Action::Forward),
                "turn_left" | "left" => Ok(Action::TurnLeft),
                "turn_right" | "right" => Ok(Action::TurnRight),
                "stop" => Ok(Action::Stop),
                _ => Err(SimError::UnknownAction {
                    index,
                    word: word.to_string(),
                }),
            },
        )
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_and_names_bad_words() {
        assert_eq!(
            parse_actions("  Forward\tturn-right  STOP ").unwrap(),
            [Action::Forward, Action::TurnRight, Action::Stop]
        );
        assert!(parse_actions("").unwrap().is_empty());
        let e = parse_actions("forward forwad").unwrap_err();
        assert_eq!(
            e,
            SimError::UnknownAction {
                index: 1,
                word: "forwad".into()
            }
        );
    }
}
