//! Verb classes: which words move, turn, stop, pass, enter, exit, see, reach or name a task.

/// Verb classes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Verb {
    Motion,
    Turn,
    Stop,
    Pass,
    Enter,
    Exit,
    See,
    Reach,
    /// A task verb of REVERIE-style goals ("clean the table"): the robot stops at the object.
    Task,
}

pub(super) fn verb_class(w: &str) -> Option<Verb> {
    use Verb::*;
    Some(match w {
        "go" | "goes" | "going" | "went" | "walk" | "walks" | "walking" | "walked" | "move"
        | "moving" | "head" | "heading" | "proceed" | "proceeds" | "proceeding" | "continue"
        | "continues" | "continuing" | "keep" | "keeping" | "travel" | "traveling"
        | "travelling" | "come" | "coming" | "follow" | "following" | "navigate" | "get"
        | "getting" | "cross" | "crossing" | "climb" | "climbing" | "descend" | "descending"
        | "ascend" | "take" | "taking" | "use" | "using" | "run" | "make" | "hang" | "exiting_"
        | "advance" | "drive" | "roll" | "wander" => Motion,
        "turn" | "turns" | "turning" | "bear" | "veer" | "veering" | "swing" | "curve"
        | "rotate" | "spin" | "pivot" => Turn,
        "stop" | "stops" | "stopping" | "wait" | "waiting" | "stand" | "standing" | "halt"
        | "remain" | "stay" | "finish" | "pause" | "park" => Stop,
        "pass" | "passes" | "passing" | "passed" => Pass,
        "enter" | "entering" | "entered" => Enter,
        "exit" | "exits" | "exiting" | "exited" | "leave" | "leaving" => Exit,
        "see" | "seeing" | "find" | "notice" | "spot" | "look" | "face" | "view" => See,
        "reach" | "reaching" | "reached" | "arrive" | "arriving" | "approach" | "approaching"
        | "hit" => Reach,
        "clean" | "wipe" | "pick" | "bring" | "grab" | "dust" | "pull" | "push" | "fix"
        | "check" | "sit" | "remove" | "replace" | "open" | "close" | "water" | "wash"
        | "polish" | "adjust" | "put" | "flip" | "fluff" | "tidy" | "lift" | "fetch"
        | "straighten" | "rearrange" | "vacuum" | "sweep" | "mop" | "unplug" | "plug"
        | "switch" | "empty" | "set" | "place" | "hang_" | "collect" | "retrieve" | "organize"
        | "fold" | "make_" | "inspect" | "examine" | "scrub" | "lay" | "shut" | "flush" => Task,
        _ => return None,
    })
}
