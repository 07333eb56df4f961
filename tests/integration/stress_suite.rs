//! The stress suite (src/stress), one test per group: every case must render sanely
//! (no panic, no NaN or infinity, bounded steps, within tolerance) or fail with a clear
//! error. `latticeray stress` runs the same cases plus the largest image.

use latticeray::stress::{cases, run_all, Suite};

fn run_group(group: &str) {
    let cases = cases(Suite::Test, Some(group));
    assert!(!cases.is_empty(), "no cases in group {group}");
    let outcomes = run_all(&cases, &mut |_| {});
    let failures: Vec<String> = outcomes
        .iter()
        .filter_map(|o| o.problem.as_ref().map(|p| format!("{}: {p}", o.name)))
        .collect();
    assert!(
        failures.is_empty(),
        "{} of {} {group} cases failed:\n{}",
        failures.len(),
        outcomes.len(),
        failures.join("\n")
    );
}

#[test]
fn rays_along_special_directions_and_grazing() {
    run_group("rays");
}

#[test]
fn eyes_on_lattice_points_inside_and_far() {
    run_group("eyes");
}

#[test]
fn degenerate_and_extreme_volumes() {
    run_group("volumes");
}

#[test]
fn cameras_at_their_limits() {
    run_group("camera");
}

/// The checks can fail: a tolerance nobody meets is reported.
#[test]
fn a_case_over_its_tolerance_fails() {
    use latticeray::stress::{Expect, Hits, StressCase, Tolerance};
    let scene = serde_json::json!({
        "volume": {"synthetic": {"kind": "sphere", "size": [12, 12, 12]}},
        "camera": {"eye": [40, -30, 20], "target": [5.5, 5.5, 5.5]},
        "image": {"width": 8, "height": 8}
    });
    let strict = Tolerance {
        hits: Hits::AtLeast(0.05),
        normal_mean_deg: 0.0,
        silhouette: 0.0,
        depth_p95: 0.0,
    };
    let case = StressCase::scene("t", "strict".into(), scene.clone(), Expect::Render(strict));
    let problem = case.run().expect_err("no render has zero error");
    assert!(problem.contains("normal_mean_deg"), "{problem}");
    let nothing = StressCase::scene(
        "t",
        "no hits expected".into(),
        scene,
        Expect::Render(Tolerance::LOOSE.with_hits(Hits::None)),
    );
    assert!(nothing.run().is_err());
}
