//! Regression (issue 11): `nlslam generate` over freshly generated and imported worlds wrote an
//! episode whose start put the robot disc inside an obstacle, because the generator checked the
//! inflated planning grid and the simulator checks the exact geometry; `eval` then refused it.
//! Every generated episode must pass the simulator's own collision test (parry2d [`Scene`] with
//! the robot radius) at its start and all along its reference path.

use nalgebra::Point2;
use nlslam_episodes::{EpisodeGeneratorConfig, NavWorld, WorldMap, generate_set};
use nlslam_world::{
    GridConfig, ImportConfig, LayoutKind, Scene, WorldGeneratorConfig as WorldGenConfig, generate,
    import_ros,
};

fn maps() -> std::path::PathBuf {
    nlslam_shared_data::path("maps")
}

#[test]
fn issue_11_start_inside_obstacle_on_generated_or_imported_world() {
    let grid = GridConfig::default();
    let mut worlds = vec![
        generate(
            "fresh_house",
            9001,
            &WorldGenConfig::for_kind(LayoutKind::House),
        )
        .unwrap(),
        generate(
            "fresh_office",
            9002,
            &WorldGenConfig::for_kind(LayoutKind::Office),
        )
        .unwrap(),
    ];
    for yaml in [
        "aws_small_house/map.yaml",
        "houseexpo/raster/616b8b905c793034ca57032351589df0.yaml",
    ] {
        worlds.push(import_ros(&maps().join(yaml), 3, &ImportConfig::default()).unwrap());
    }
    let maps: Vec<WorldMap> = worlds
        .iter()
        .map(|w| WorldMap::new(&format!("{}.json", w.name), w.clone(), &grid).unwrap())
        .collect();
    let nav: Vec<&dyn NavWorld> = maps.iter().map(|m| m as &dyn NavWorld).collect();
    let episodes =
        generate_set(&nav, 48, 11, "issue11", &EpisodeGeneratorConfig::default()).unwrap();
    let scenes: Vec<Scene> = worlds.iter().map(Scene::new).collect();
    for (i, e) in episodes.iter().enumerate() {
        let scene = &scenes[i % scenes.len()];
        let free = |p: [f64; 2]| !scene.disc_collides(Point2::new(p[0], p[1]), grid.robot_radius_m);
        assert!(
            free([e.start.x_m, e.start.y_m]),
            "{}: start {:?}",
            e.id,
            e.start
        );
        for w in e.reference_path.windows(2) {
            for k in 0..=10 {
                let t = k as f64 / 10.0;
                let p = [
                    w[0][0] + t * (w[1][0] - w[0][0]),
                    w[0][1] + t * (w[1][1] - w[0][1]),
                ];
                assert!(free(p), "{}: reference path collides at {p:?}", e.id);
            }
        }
    }
}
