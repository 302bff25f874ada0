//! The document's shape against what was read from it. serde reads a fixed-length array from
//! its first elements and ignores the rest (`eye = [0, 1, 4, 7]`), and reads a struct from a
//! positional array (`output = [16, 8, 3]`); neither is what the writer meant. The scene, written
//! back, has exactly the shape it was read as, so any difference from the document is an element
//! or a table serde dropped or reinterpreted.

use toml::Value;

use super::{Scene, SceneError};

/// Refuse a document whose arrays or tables were not read whole into `scene`.
pub fn check(doc: &toml::Table, scene: &Scene, origin: &str) -> Result<(), SceneError> {
    // A scene that cannot be written as TOML is not one serde could have read short: nothing to
    // compare with, and the values are checked by `validate` anyway.
    let Ok(Value::Table(read)) = Value::try_from(scene) else {
        return Ok(());
    };
    let problem = tables(doc, &read, "");
    problem.map_or(Ok(()), |(key, problem)| {
        Err(SceneError::Invalid {
            origin: origin.to_string(),
            key,
            problem,
        })
    })
}

fn tables(doc: &toml::Table, read: &toml::Table, path: &str) -> Option<(String, String)> {
    doc.iter().find_map(|(k, v)| {
        let key = if path.is_empty() {
            k.clone()
        } else {
            format!("{path}.{k}")
        };
        // A key read as absent (a `None` it names) has nothing to compare.
        read.get(k).and_then(|r| values(v, r, &key))
    })
}

fn values(doc: &Value, read: &Value, key: &str) -> Option<(String, String)> {
    match (doc, read) {
        (Value::Table(d), Value::Table(r)) => tables(d, r, key),
        (Value::Array(_), Value::Table(_)) => Some((
            key.into(),
            "is a table: write its keys by name ([table] or key = { name = value, … }), not as an array".into(),
        )),
        (Value::Array(d), Value::Array(r)) if d.len() != r.len() => Some((
            key.into(),
            format!(
                "has {} elements; it takes {}",
                d.len(),
                r.len()
            ),
        )),
        (Value::Array(d), Value::Array(r)) => d
            .iter()
            .zip(r)
            .enumerate()
            .find_map(|(i, (d, r))| values(d, r, &format!("{key}[{i}]"))),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use crate::scene::validate::testing::parse;

    fn refused(text: &str) -> String {
        parse(text).unwrap_err().to_string()
    }

    #[test]
    fn an_array_longer_than_its_type_is_refused_naming_the_key() {
        let e = refused("[camera]\neye = [0, 1, 4, 7]\n[fountain]\n");
        assert!(e.contains("`camera.eye` has 4 elements; it takes 3"), "{e}");
        let e =
            refused("[output]\nbackground = [0.1, 0, 0, \"junk\", { a = 1 }, nan]\n[fountain]\n");
        assert!(e.contains("`output.background` has 6 elements"), "{e}");
    }

    #[test]
    fn a_table_written_as_a_positional_array_is_refused() {
        let e = refused("output = [16, 8, 3]\n[fountain]\n");
        assert!(e.contains("`output` is a table"), "{e}");
    }

    #[test]
    fn every_builtin_scene_has_the_shape_it_is_read_as() {
        for (name, _, _) in crate::scene::BUILTIN {
            let scene = crate::scene::Scene::load(name).unwrap();
            // Written back as TOML, or the check above would have compared nothing.
            assert!(toml::Value::try_from(&scene).is_ok(), "{name}");
        }
    }
}
