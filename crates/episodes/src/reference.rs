//! Referring expressions: how an instruction names a world object ("the blue chair"), and how
//! distinctive that name is in its world.

use nlslam_seed::Rng;
use nlslam_world::WorldObject;
use nlslam_world::{AttributeKind, Vocabulary};
use rand::RngExt;

/// How the generator decides to name landmarks (a part of [`crate::EpisodeGeneratorConfig`]).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ReferenceConfig {
    /// Probability that a landmark whose category has several instances in the world is named by
    /// its bare category (or a shared attribute), i.e. ambiguously, even if an attribute could
    /// single it out (default 0.15). Otherwise such a landmark is named with a distinguishing
    /// attribute (or pair of attributes), and skipped when it has none.
    pub ambiguous_share: f64,
    /// Probability of keeping a candidate landmark whose category has a look-alike category
    /// present in the same world (default 0.5); such landmarks are skipped otherwise.
    pub lookalike_keep: f64,
    /// Probability of naming one attribute of a landmark that needs none to be unique
    /// (default 0.5), for variety ("the sofa" / "the leather sofa").
    pub attribute_prob: f64,
}

impl Default for ReferenceConfig {
    fn default() -> Self {
        ReferenceConfig {
            ambiguous_share: 0.15,
            lookalike_keep: 0.5,
            attribute_prob: 0.5,
        }
    }
}

/// A way of naming one world object.
#[derive(Debug, Clone, PartialEq)]
pub struct Reference {
    /// The object named.
    pub object_id: u32,
    /// The noun phrase without article, lower case (`"large blue chair"`).
    pub phrase: String,
    /// The object's category (`"chair"`).
    pub category: String,
    /// The attribute words used, in phrase order.
    pub attributes: Vec<String>,
    /// Whether another object of the world matches the phrase too.
    pub ambiguous: bool,
    /// Whether the category has several instances in the world.
    pub multi_instance: bool,
    /// Whether a look-alike category of this one is present in the world.
    pub lookalike: bool,
}

/// English order of adjectives: size, then colour, then material (by the world vocabulary that
/// gave the object its attributes; the one attribute order of the workspace).
fn attribute_rank(vocab: &Vocabulary, w: &str) -> u8 {
    match vocab.attribute_kind(w) {
        Some(AttributeKind::Size) => 0,
        Some(AttributeKind::Colour) => 1,
        Some(AttributeKind::Material) => 2,
        None => 3,
    }
}

fn matches(o: &WorldObject, category: &str, attrs: &[String]) -> bool {
    o.category == category && attrs.iter().all(|a| o.attributes.contains(a))
}

/// Name `obj` among `world`'s objects. Returns `None` when the candidate is skipped: a look-alike
/// category is present and the draw says skip it, or it is one of several instances with no
/// distinguishing attribute and the ambiguity draw did not come up. With `force`, never skip:
/// fall back to the bare (possibly ambiguous) category.
pub fn refer(
    obj: &WorldObject,
    world: &[WorldObject],
    vocab: &Vocabulary,
    cfg: &ReferenceConfig,
    force: bool,
    rng: &mut Rng,
) -> Option<Reference> {
    let others: Vec<&WorldObject> = world
        .iter()
        .filter(|o| o.id != obj.id && o.category == obj.category)
        .collect();
    let lookalike = world
        .iter()
        .any(|o| vocab.are_look_alikes(&obj.category, &o.category));
    let keep_lookalike = rng.random::<f64>() < cfg.lookalike_keep;
    if lookalike && !keep_lookalike && !force {
        return None;
    }
    let draw_ambiguous = rng.random::<f64>() < cfg.ambiguous_share;
    let draw_attr = rng.random::<f64>() < cfg.attribute_prob;
    let pick = rng.random::<u64>();
    let attrs: &[String] = &obj.attributes;
    let mut chosen: Vec<String> = Vec::new();
    if others.is_empty() {
        if draw_attr && !attrs.is_empty() {
            chosen.push(attrs[(pick % attrs.len() as u64) as usize].clone());
        }
    } else if draw_ambiguous {
        // Bare category, or an attribute shared with another instance.
        let shared: Vec<&String> = attrs
            .iter()
            .filter(|a| others.iter().any(|o| o.attributes.contains(a)))
            .collect();
        if draw_attr && !shared.is_empty() {
            chosen.push(shared[(pick % shared.len() as u64) as usize].clone());
        }
    } else {
        let singles: Vec<&String> = attrs
            .iter()
            .filter(|a| !others.iter().any(|o| o.attributes.contains(a)))
            .collect();
        let mut pairs: Vec<[&String; 2]> = Vec::new();
        for (i, a) in attrs.iter().enumerate() {
            for b in &attrs[i + 1..] {
                let pair = [a.clone(), b.clone()];
                if !others.iter().any(|o| matches(o, &obj.category, &pair)) {
                    pairs.push([a, b]);
                }
            }
        }
        if !singles.is_empty() {
            chosen.push(singles[(pick % singles.len() as u64) as usize].clone());
        } else if !pairs.is_empty() {
            let [a, b] = pairs[(pick % pairs.len() as u64) as usize];
            chosen.extend([a.clone(), b.clone()]);
        } else if !force {
            return None;
        }
    }
    chosen.sort_by_key(|w| attribute_rank(vocab, w));
    let ambiguous = others.iter().any(|o| matches(o, &obj.category, &chosen));
    let mut phrase = chosen.join(" ");
    if !phrase.is_empty() {
        phrase.push(' ');
    }
    phrase.push_str(&obj.category);
    Some(Reference {
        object_id: obj.id,
        phrase,
        category: obj.category.clone(),
        attributes: chosen,
        ambiguous,
        multi_instance: !others.is_empty(),
        lookalike,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use nlslam_seed::{Purpose, Stream};

    fn obj(id: u32, category: &str, attrs: &[&str]) -> WorldObject {
        WorldObject {
            attributes: attrs.iter().map(|s| s.to_string()).collect(),
            size_m: [0.5, 0.5],
            ..WorldObject::point(id, category, [0.0, 0.0])
        }
    }

    #[test]
    fn distinguishing_attribute_is_used() {
        let world = vec![
            obj(0, "chair", &["blue", "wooden"]),
            obj(1, "chair", &["red", "wooden"]),
            obj(2, "piano", &["black"]),
        ];
        let cfg = ReferenceConfig {
            ambiguous_share: 0.0,
            ..Default::default()
        };
        let v = Vocabulary::builtin();
        for k in 0..50 {
            let mut rng = Stream::indexed(1, k, Purpose::EpisodeGen);
            let r = refer(&world[0], &world, v, &cfg, false, &mut rng).unwrap();
            assert_eq!(r.phrase, "blue chair");
            assert!(!r.ambiguous && r.multi_instance);
            let p = refer(&world[2], &world, v, &cfg, false, &mut rng).unwrap();
            assert!(p.phrase == "piano" || p.phrase == "black piano");
            assert!(!p.ambiguous && !p.multi_instance);
        }
    }

    #[test]
    fn indistinguishable_instances_are_skipped_or_ambiguous() {
        let world = vec![obj(0, "door", &["white"]), obj(1, "door", &["white"])];
        let v = Vocabulary::builtin();
        let cfg = ReferenceConfig {
            ambiguous_share: 0.3,
            ..Default::default()
        };
        let mut kept = 0;
        for k in 0..2000 {
            let mut rng = Stream::indexed(2, k, Purpose::EpisodeGen);
            if let Some(r) = refer(&world[0], &world, v, &cfg, false, &mut rng) {
                assert!(r.ambiguous);
                kept += 1;
            }
            let mut rng = Stream::indexed(3, k, Purpose::EpisodeGen);
            assert!(
                refer(&world[0], &world, v, &cfg, true, &mut rng)
                    .unwrap()
                    .ambiguous
            );
        }
        // Kept at the configured share, within 4 sigma.
        let p = kept as f64 / 2000.0;
        assert!(
            (p - 0.3).abs() < 4.0 * (0.3f64 * 0.7 / 2000.0).sqrt(),
            "{p}"
        );
    }

    #[test]
    fn lookalikes_kept_at_configured_share() {
        let world = vec![obj(0, "television", &[]), obj(1, "fireplace", &[])];
        let v = Vocabulary::builtin();
        let cfg = ReferenceConfig::default();
        let kept = (0..2000)
            .filter(|&k| {
                let mut rng = Stream::indexed(4, k, Purpose::EpisodeGen);
                refer(&world[0], &world, v, &cfg, false, &mut rng)
                    .map(|r| assert!(r.lookalike))
                    .is_some()
            })
            .count();
        let p = kept as f64 / 2000.0;
        assert!((p - 0.5).abs() < 4.0 * (0.25f64 / 2000.0).sqrt(), "{p}");
    }

    #[test]
    fn adjective_order() {
        let world = vec![
            obj(0, "table", &["wooden", "large"]),
            obj(1, "table", &["wooden", "small"]),
            obj(2, "table", &["metal", "large"]),
        ];
        let cfg = ReferenceConfig {
            ambiguous_share: 0.0,
            ..Default::default()
        };
        let mut rng = Stream::indexed(5, 0, Purpose::EpisodeGen);
        let r = refer(
            &world[0],
            &world,
            Vocabulary::builtin(),
            &cfg,
            false,
            &mut rng,
        )
        .unwrap();
        assert_eq!(r.phrase, "large wooden table");
        assert!(!r.ambiguous);
    }
}
