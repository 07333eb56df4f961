//! The stress suite (src/stress), one test per group: every case must render sanely
//! (no panic, no NaN or infinity, bounded steps, within tolerance) or fail with a clear
//! error. `latticeray stress` runs the same cases plus the largest image.

use latticeray::stress::{cases, run_all, Expect, Outcome, StressCase, Suite};

/// A case's bounds on normal_mean_deg, silhouette and depth_p95, if it bounds any.
fn error_bounds(case: &StressCase) -> Option<[f64; 3]> {
    let Expect::Render(t) = case.expect() else {
        return None;
    };
    let bounds = [t.normal_mean_deg, t.silhouette, t.depth_p95];
    bounds.iter().any(|b| b.is_finite()).then_some(bounds)
}

/// Prints, per set of error bounds, the worst figures of the cases it bounds.
fn print_worst_errors(group: &str, cases: &[StressCase], outcomes: &[Outcome]) {
    let mut sets: Vec<[f64; 3]> = Vec::new();
    for bounds in cases.iter().filter_map(error_bounds) {
        if !sets.contains(&bounds) {
            sets.push(bounds);
        }
    }
    for bounds in sets {
        let mut worst = [(0.0f64, ""); 3];
        let mut count = 0;
        for (case, outcome) in cases.iter().zip(outcomes) {
            let Some(e) = outcome
                .errors
                .filter(|_| error_bounds(case) == Some(bounds))
            else {
                continue;
            };
            count += 1;
            let figures = [e.normal_mean_deg, e.silhouette_mismatch, e.depth_p95];
            for (w, f) in worst.iter_mut().zip(figures) {
                if f > w.0 {
                    *w = (f, &outcome.name);
                }
            }
        }
        let names = ["normal_mean_deg", "silhouette", "depth_p95"];
        let text: Vec<String> = (0..3)
            .map(|i| {
                format!(
                    "{} {:.4} ≤ {} ({})",
                    names[i], worst[i].0, bounds[i], worst[i].1
                )
            })
            .collect();
        println!("{group}, {count} cases: worst {}", text.join(", "));
    }
}

fn run_group(group: &str) {
    let cases = cases(Suite::Test, Some(group));
    assert!(!cases.is_empty(), "no cases in group {group}");
    let outcomes = run_all(&cases, &mut |_| {});
    print_worst_errors(group, &cases, &outcomes);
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
    use latticeray::stress::{Hits, Tolerance};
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
