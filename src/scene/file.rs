//! The scene document as written, every simulation table optional, and the rule of one
//! simulation per scene that turns it into a [`Scene`].

use serde::{Deserialize, Serialize};

use super::{
    Camera, Fountain, Output, Pool, Rain, Scene, SceneError, SimConfig, Sky, Sph, Surface,
};

/// The document as written: every simulation table optional. Only `into_scene` reads it, so the
/// rule of one simulation per scene is written once.
#[derive(Deserialize, Serialize)]
#[serde(deny_unknown_fields, rename = "Scene")]
pub(super) struct SceneFile {
    #[serde(default)]
    name: String,
    #[serde(default)]
    output: Output,
    #[serde(default)]
    camera: Camera,
    fountain: Option<Fountain>,
    surface: Option<Surface>,
    /// Rain drops falling onto the `[surface]`.
    rain: Option<Rain>,
    /// 2D smoothed-particle hydrodynamics in the x–y plane.
    sph: Option<Sph>,
    /// Absent from SPH scenes' documents, which refuse them.
    #[serde(skip_serializing_if = "Option::is_none")]
    sky: Option<Sky>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pool: Option<Pool>,
}

impl SceneFile {
    /// The scene these tables describe: exactly one simulation table, `[rain]` only with a
    /// `[surface]`. `origin` names the document in the error.
    pub(super) fn into_scene(self, origin: &str, default_name: &str) -> Result<Scene, SceneError> {
        let invalid = |key: &str, problem: &str| SceneError::Invalid {
            origin: origin.to_string(),
            key: key.to_string(),
            problem: problem.to_string(),
        };
        let SceneFile {
            name,
            output,
            camera,
            fountain,
            surface,
            mut rain,
            sph,
            sky,
            pool,
        } = self;
        let sim = match (fountain, surface, sph) {
            (Some(f), None, None) => SimConfig::Fountain(f),
            (None, Some(surface), None) => SimConfig::Surface {
                surface,
                rain: rain.take(),
            },
            (None, None, Some(s)) => SimConfig::Sph(s),
            (None, None, None) if rain.is_some() => {
                return Err(invalid(
                    "rain",
                    "needs a [surface] to fall on: add a [surface] table (rain is part of the surface simulation)",
                ));
            }
            (None, None, None) => {
                return Err(invalid(
                    "fountain",
                    "is missing: a scene needs one simulation table ([fountain], [surface] or [sph])",
                ));
            }
            (_, _, sph) => {
                return Err(invalid(
                    if sph.is_some() { "sph" } else { "surface" },
                    "cannot be combined with another simulation table: a scene runs one simulation",
                ));
            }
        };
        if rain.is_some() {
            return Err(invalid("rain", "needs a [surface] to fall on"));
        }
        if matches!(sim, SimConfig::Sph(_)) {
            for (key, table) in [("sky", sky.is_some()), ("pool", pool.is_some())] {
                if table {
                    return Err(invalid(
                        key,
                        "is for the surface and fountain scenes: an SPH scene is a 2D side view of its tank; remove the table",
                    ));
                }
            }
        }
        let name = if name.is_empty() {
            default_name.to_string()
        } else {
            name
        };
        Ok(Scene {
            name,
            output,
            camera,
            sim,
            sky: sky.unwrap_or_default(),
            pool: pool.unwrap_or_default(),
        })
    }
}

impl From<Scene> for SceneFile {
    fn from(scene: Scene) -> SceneFile {
        let (mut fountain, mut surface, mut rain, mut sph) = (None, None, None, None);
        let surroundings = !matches!(scene.sim, SimConfig::Sph(_));
        match scene.sim {
            SimConfig::Fountain(f) => fountain = Some(f),
            SimConfig::Surface {
                surface: s,
                rain: r,
            } => (surface, rain) = (Some(s), r),
            SimConfig::Sph(s) => sph = Some(s),
        }
        SceneFile {
            name: scene.name,
            output: scene.output,
            camera: scene.camera,
            fountain,
            surface,
            rain,
            sph,
            sky: surroundings.then_some(scene.sky),
            pool: surroundings.then_some(scene.pool),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::Scene;
    use super::*;
    use crate::scene::validate::testing::{assert_refused, parse};

    #[test]
    fn a_scene_runs_exactly_one_simulation() {
        let sph = "[sph]\ndomain = [0, 0, 1, 1]\nblocks = [[0, 0, 0.5, 0.5]]\n";
        assert_refused(&[
            ("[output]\n", "fountain"),
            ("[rain]\n[fountain]\n", "rain"),
            ("[rain]\n", "rain"),
            ("[surface]\n[fountain]\n", "surface"),
            (&format!("{sph}[fountain]\n"), "sph"),
            (&format!("{sph}[surface]\n[rain]\n"), "sph"),
        ]);
        // The wording a user sees is what it was before `SimConfig`.
        let problem = |text: &str| match parse(text) {
            Err(SceneError::Invalid { problem, .. }) => problem,
            other => panic!("{text}: {other:?}"),
        };
        assert_eq!(
            problem("[output]\n"),
            "is missing: a scene needs one simulation table ([fountain], [surface] or [sph])"
        );
        assert_eq!(
            problem("[surface]\n[fountain]\n"),
            "cannot be combined with another simulation table: a scene runs one simulation"
        );
        assert_eq!(
            problem("[rain]\n[fountain]\n"),
            "needs a [surface] to fall on"
        );
        let s = parse("[surface]\n[rain]\n").unwrap();
        assert!(matches!(s.sim, SimConfig::Surface { rain: Some(_), .. }));
    }

    /// What `checkpoint::fingerprint` hashes into every checkpoint: computed on the scene as it
    /// was before `SimConfig` (one optional field per table), so old checkpoints still resume.
    #[test]
    fn a_scene_serialises_in_the_flat_file_shape() {
        let rain = Scene::load("surface-rain").unwrap();
        assert_eq!(
            serde_json::to_string(&rain).unwrap(),
            r#"{"name":"surface-rain","output":{"width":1280,"height":720,"frames":300,"fps":50.0,"steps_per_frame":2,"samples":1,"background":[0.02,0.03,0.06],"png_compression":"fast"},"camera":{"eye":[0.0,1.55,2.25],"look_at":[0.0,-0.25,-0.15],"up":[0.0,1.0,0.0],"fov_y_deg":45.0,"near":0.1,"far":100.0},"fountain":null,"surface":{"cols":256,"rows":256,"cell_size":0.01,"wave_speed":0.5,"dt":0.01,"auto_substeps":false,"max_substeps":16,"damping":0.3,"damping_per_step":null,"initial":{"shape":"flat"},"strokes":[],"colour":[0.05,0.25,0.45],"shininess":100.0},"rain":{"seed":1,"rate":25.0,"area":null,"height":1.2,"velocity":[0.0,-1.5,0.0],"speed_variance":0.2,"gravity":9.81,"size":0.015,"impact":1.0,"radius":0.025,"colour":[0.75,0.85,1.0,0.8]},"sph":null,"sky":{"show":true,"zenith":[0.22,0.42,0.72],"horizon":[0.72,0.82,0.92],"ground":[0.42,0.43,0.38],"sun":[0.0,0.5,-1.0]},"pool":{"show":true,"depth":0.3,"rim":0.05,"deck":0.6,"tile":0.16,"size":null,"colour":[0.45,0.72,0.8],"grout":[0.88,0.92,0.92],"deck_colour":[0.66,0.62,0.55],"clarity":0.6}}"#
        );
        let emitter = Scene::load("sph-emitter").unwrap();
        assert_eq!(
            crate::checkpoint::fingerprint(&emitter),
            r#"{"camera":{"eye":[0.5,0.5,2.0999999046325684],"far":100.0,"fov_y_deg":30.0,"look_at":[0.5,0.5,0.0],"near":0.10000000149011612,"up":[0.0,1.0,0.0]},"fountain":null,"name":"sph-emitter","output":{"background":[0.019999999552965164,0.029999999329447746,0.05999999865889549],"height":720,"samples":1,"steps_per_frame":2,"width":1280},"rain":null,"sph":{"artificial_viscosity":0.1,"blocks":[],"cfl":0.4,"colour_by":"speed","colour_range":null,"density_tolerance":0.0005,"divergence_tolerance":0.001,"domain":[0.0,0.0,1.0,1.0],"dt":0.01,"emitter":{"direction_deg":-15.0,"max_particles":1200,"position":[0.08,0.85],"rate":120.0,"speed":1.5,"start":0.0},"fixed_dt":null,"gamma":7.0,"gravity":9.81,"gravity_ramp":0.0,"kernel":"wendland","liquid":{"colour":[0.1599999964237213,0.5199999809265137,0.800000011920929],"deep_colour":[0.019999999552965164,0.10000000149011612,0.30000001192092896],"depth":0.25,"foam_colour":[0.9200000166893005,0.9599999785423279,1.0,0.8500000238418579],"foam_density":0.5,"foam_speed":null,"radius":2.0,"rim_colour":[0.800000011920929,0.9300000071525574,1.0],"wall_colour":[0.41999998688697815,0.44999998807907104,0.5]},"look":"liquid","max_iterations":100,"max_substeps":10000,"min_iterations":2,"point_size":null,"rest_density":1000.0,"seed":1,"solver":"dfsph","sound_speed":0.0,"spacing":0.01,"state":"tait","support":3.0,"viscosity":1e-6,"wall_friction":0.005,"walls":"particles"},"surface":null}"#
        );
        let mut finer = emitter.clone();
        finer.sph_mut().unwrap().spacing = 0.005;
        let now = crate::checkpoint::fingerprint(&finer);
        let saved = crate::checkpoint::fingerprint(&emitter);
        let d = crate::checkpoint::difference(&saved, &now).unwrap();
        assert!(d.starts_with("sph.spacing: 0.01"), "{d}");
    }
}
