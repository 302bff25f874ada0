//! `--sweep key=v1,v2,…`: one render per value (per combination, with several `--sweep`s),
//! each into its own folder `OUT/key=value` with its `--set`s in its `render.json`, so every
//! result says what made it. `--variant I` (or `auto`, from a job array's index) renders one.

use super::part;
use super::request::Request;
pub use super::request::VariantSpec;

/// Most variants one call may expand to: each is a folder and a render.
pub const MAX_VARIANTS: usize = 10_000;

/// One `--sweep key=v1,v2`: the key and its values, split at the commas outside brackets,
/// braces and quotes (`camera.eye=[0,1,4],[0,2,5]` is two values).
fn parse(sweep: &str) -> Result<(String, Vec<String>), String> {
    let Some((key, values)) = sweep.split_once('=') else {
        return Err(format!(
            "--sweep `{sweep}` has no `=`: write key=value1,value2 (sph.spacing=0.01,0.005)"
        ));
    };
    let key = key.trim();
    if key.is_empty() {
        return Err(format!("--sweep `{sweep}` names no key"));
    }
    let mut out = Vec::new();
    let (mut depth, mut quoted, mut cur) = (0i32, false, String::new());
    for c in values.chars() {
        match c {
            '"' => quoted = !quoted,
            '[' | '{' if !quoted => depth += 1,
            ']' | '}' if !quoted => depth -= 1,
            ',' if !quoted && depth == 0 => {
                out.push(std::mem::take(&mut cur));
                continue;
            }
            _ => {}
        }
        cur.push(c);
    }
    out.push(cur);
    let out: Vec<String> = out.into_iter().map(|v| v.trim().to_string()).collect();
    if out.iter().any(|v| v.is_empty()) {
        return Err(format!(
            "--sweep `{sweep}`: a value is empty; write key=value1,value2"
        ));
    }
    Ok((key.to_string(), out))
}

/// Every combination of the sweeps' values, as `--set`s, the first sweep varying slowest.
pub fn variants(sweeps: &[String]) -> Result<Vec<Vec<String>>, String> {
    let parsed: Vec<(String, Vec<String>)> =
        sweeps.iter().map(|s| parse(s)).collect::<Result<_, _>>()?;
    let count = parsed
        .iter()
        .try_fold(1usize, |n, (_, v)| n.checked_mul(v.len()))
        .filter(|&n| n <= MAX_VARIANTS);
    let Some(count) = count else {
        return Err(format!(
            "--sweep: the values make more than {MAX_VARIANTS} variants; sweep fewer values"
        ));
    };
    let mut all = Vec::with_capacity(count);
    for k in 0..count {
        let mut rest = k;
        let mut sets = vec![String::new(); parsed.len()];
        for (i, (key, values)) in parsed.iter().enumerate().rev() {
            sets[i] = format!("{key}={}", values[rest % values.len()]);
            rest /= values.len();
        }
        all.push(sets);
    }
    Ok(all)
}

/// A variant's folder under `--out`: its `--set`s, joined by commas, as one path component.
pub fn folder(variant: &[String]) -> String {
    let name: String = variant
        .join(",")
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "._-=,+".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect();
    // Long values (arrays) are cut: the full `--set`s are in the folder's render.json.
    name.chars().take(120).collect()
}

/// The requests of a sweep: one per variant chosen, each with the variant's `--set`s after the
/// call's, into `OUT/<variant>`, its files named for the variant.
pub fn expand(request: &Request) -> Result<Vec<Request>, String> {
    if request.scenes.len() != 1 {
        return Err("--sweep varies one scene: give one".into());
    }
    if request.part.is_some() || request.checkpoints.is_some() || request.from_checkpoint.is_some()
    {
        return Err(
            "--sweep renders whole variants: --part, --checkpoints and --from-checkpoint are for one render"
                .into(),
        );
    }
    let all = variants(&request.sweep)?;
    let chosen: Vec<(usize, Vec<String>)> = match request.variant {
        None => all.into_iter().enumerate().collect(),
        Some(spec) => {
            let index = match spec {
                VariantSpec::Index(i) => i as u64,
                VariantSpec::Auto => {
                    part::variant_from_engine(all.len() as u64, |k| std::env::var(k).ok())?
                }
            };
            let Some(v) = all.get(index as usize) else {
                return Err(format!(
                    "--variant {index}: the sweep has {} variants (0 to {})",
                    all.len(),
                    all.len() - 1
                ));
            };
            vec![(index as usize, v.clone())]
        }
    };
    let mut names: Vec<String> = Vec::new();
    let mut out = Vec::new();
    for (_, variant) in chosen {
        let name = folder(&variant);
        if names.contains(&name) {
            return Err(format!(
                "--sweep: two variants would share the folder {name}: give distinct values"
            ));
        }
        names.push(name.clone());
        let mut r = request.clone();
        r.sweep.clear();
        r.variant = None;
        r.sets.extend(variant);
        r.out = request.out.join(&name);
        r.files = request.files.for_scene(&name);
        out.push(r);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_split_outside_brackets_and_combine_first_slowest() {
        assert_eq!(
            parse("camera.eye=[0,1,4], [0,2,5]").unwrap().1,
            ["[0,1,4]", "[0,2,5]"]
        );
        assert_eq!(parse(r#"name="a,b",c"#).unwrap().1, [r#""a,b""#, "c"]);
        let v = variants(&["a=1,2".into(), "b=x,y,z".into()]).unwrap();
        assert_eq!(v.len(), 6);
        assert_eq!(v[0], ["a=1", "b=x"]);
        assert_eq!(v[1], ["a=1", "b=y"]);
        assert_eq!(v[5], ["a=2", "b=z"]);
        assert_eq!(folder(&v[4]), "a=2,b=y");
        assert_eq!(folder(&["camera.eye=[0,1,4]".into()]), "camera.eye=_0,1,4_");
        for (bad, says) in [("a", "no `=`"), ("=1", "no key"), ("a=1,,2", "empty")] {
            let e = variants(&[bad.into()]).unwrap_err();
            assert!(e.contains(says), "{bad}: {e}");
        }
        let huge: Vec<String> = (0..5)
            .map(|i| format!("k{i}=1,2,3,4,5,6,7,8,9,10"))
            .collect();
        assert!(variants(&huge).unwrap_err().contains("more than 10000"));
    }
}
