//! Any text to the scene parser: a scene or an error, never a panic. A parsed scene's
//! synthetic volume description is checked too (it is kept as JSON by the scene).
#![no_main]

use latticeray::job::scene::VolumeSpec;
use latticeray::job::Scene;
use latticeray::volume::synthetic::SyntheticSpec;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        if let Ok(scene) = Scene::from_json(text) {
            if let VolumeSpec::Synthetic(v) = &scene.volume {
                let _ = SyntheticSpec::from_json(&v.to_string());
            }
        }
    }
});
