//! The example scenes in api/examples stay valid scenes.

use latticeray::job::Scene;

#[test]
fn example_scenes_parse_and_validate() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/api/examples");
    let mut n = 0;
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "json") {
            let text = std::fs::read_to_string(&path).unwrap();
            Scene::from_json(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            n += 1;
        }
    }
    assert!(n >= 2);
}
