//! Property test: any valid world reads back equal from the JSON its writer produces, with
//! coordinates anywhere in f64's finite range (subnormals, −0.0, 17-digit values included).

use nlslam_world::{
    Doorway, Generator, GeneratorKind, Polygon, Room, Vocabulary, World, WorldObject,
};
use proptest::prelude::*;

/// Any finite f64, weighted towards world-sized values.
fn coord() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => -100.0..100.0f64,
        1 => any::<f64>().prop_filter("finite", |x| x.is_finite()),
        1 => Just(-0.0f64),
        1 => Just(f64::MIN_POSITIVE / 8.0),
    ]
}

/// A convex quadrilateral: a rectangle of size (w, h) at (x, y), rotated by `yaw`.
fn rectangle() -> impl Strategy<Value = Polygon> {
    (coord(), coord(), 0.01..20.0f64, 0.01..20.0f64, -3.2..3.2f64)
        .prop_map(|(x, y, w, h, yaw)| Polygon::oriented_box([x, y], [w, h], yaw))
}

fn world() -> impl Strategy<Value = World> {
    let voc = Vocabulary::builtin();
    let kinds = voc.room_kinds.clone();
    let cats: Vec<String> = voc.category_names().map(str::to_string).collect();
    let attrs: Vec<String> = voc
        .colours
        .iter()
        .chain(&voc.materials)
        .chain(&voc.sizes)
        .cloned()
        .collect();
    let rooms = prop::collection::vec((prop::sample::select(kinds), rectangle()), 0..4);
    let objects = prop::collection::vec(
        (
            prop::sample::select(cats),
            prop::sample::subsequence(attrs, 0..3),
            (coord(), coord(), coord()),
            (1e-3..5.0f64, 1e-3..5.0f64),
            any::<bool>(),
            any::<prop::sample::Index>(),
        ),
        0..6,
    );
    (
        "[a-z_]{1,12}",
        prop::option::of(any::<u64>()),
        prop::collection::vec(rectangle(), 0..5),
        rooms,
        objects,
        prop::collection::vec(
            (coord(), coord(), 0.1..2.0f64, any::<prop::sample::Index>()),
            0..3,
        ),
    )
        .prop_map(|(name, seed, obstacles, rooms, objects, doors)| {
            let mut w = World::new(
                name,
                Generator {
                    kind: GeneratorKind::Manual,
                    version: "test/1".into(),
                    seed,
                    source: None,
                },
            );
            w.obstacles = obstacles;
            w.rooms = rooms
                .into_iter()
                .enumerate()
                .map(|(i, (kind, polygon))| Room {
                    name: format!("{kind}_{i}"),
                    kind,
                    polygon,
                })
                .collect();
            let names: Vec<String> = w.rooms.iter().map(|r| r.name.clone()).collect();
            if !names.is_empty() {
                w.doorways = doors
                    .into_iter()
                    .map(|(x, y, len, i)| Doorway {
                        segment: [[x, y], [x + len, y]],
                        rooms: [i.get(&names).clone(), names[0].clone()],
                    })
                    .collect();
            }
            w.objects = objects
                .into_iter()
                .enumerate()
                .map(
                    |(i, (category, attributes, (x, y, yaw), (sw, sd), blocking, room))| {
                        WorldObject {
                            id: i as u32 * 3,
                            category,
                            attributes,
                            position: [x, y],
                            yaw_rad: yaw,
                            size_m: [sw, sd],
                            room: if names.is_empty() {
                                String::new()
                            } else {
                                room.get(&names).clone()
                            },
                            blocking,
                        }
                    },
                )
                .collect();
            w
        })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]
    #[test]
    fn valid_world_round_trips_through_json(w in world()) {
        // Huge coordinates can make a rectangle numerically degenerate; such worlds are invalid.
        prop_assume!(w.validate().is_ok());
        let text = w.to_json_string();
        let back = World::from_json_str(&text).map_err(|e| TestCaseError::fail(format!("{e}\n{text}")))?;
        prop_assert_eq!(&back, &w);
        prop_assert_eq!(back.to_json_string(), text);
    }
}
