//! `splash bench`: run the chosen studies and maps, print their tables and write their files.

use std::path::Path;

use super::Which;

/// Run `which` (all when empty) with `quick` sweeps, printing each table and writing its CSV
/// and plot into `out`. The folder is checked before minutes of work.
pub fn run(which: &[Which], out: &Path, quick: bool) -> anyhow::Result<()> {
    use anyhow::Context;
    let all = [
        Which::Fountain,
        Which::Surface,
        Which::Sph,
        Which::Stability,
    ];
    let which = if which.is_empty() { &all[..] } else { which };
    // Every file it will write, judged as render judges its own, before minutes of work.
    let written: Vec<_> = which
        .iter()
        .flat_map(|w| w.files())
        .map(|name| super::files_of(out, name))
        .collect();
    let flags: Vec<(&str, &Path)> = written
        .iter()
        .flat_map(|w| [("--out", w.csv.as_path()), ("--out", w.plot.as_path())])
        .collect();
    crate::job::paths::check_files(&flags, &[], Some(out))?;
    crate::output::png::prepare_folder(out)?;
    // Held for the minutes of the run, as a render holds its folder: another bench, a render
    // or an assemble writing there is refused meanwhile.
    let _lock = crate::job::lock::acquire(out, &crate::job::lock::Claim::Whole)?;
    for &w in which {
        crate::errln!("splash bench: {} ...", w.name());
        if w == Which::Stability {
            for map in super::stability::maps(quick) {
                crate::outln!("{}", map.table());
                let written = super::write_map(&map, out)
                    .with_context(|| format!("writing {} to {}", map.name, out.display()))?;
                crate::outln!(
                    "wrote {} and {}\n",
                    written.csv.display(),
                    written.plot.display()
                );
            }
            continue;
        }
        for study in w.studies(quick) {
            crate::outln!("{}", study.table());
            let written = super::write(&study, out).with_context(|| {
                format!("writing the {} study to {}", study.name, out.display())
            })?;
            crate::outln!(
                "wrote {} and {}\n",
                written.csv.display(),
                written.plot.display()
            );
        }
    }
    Ok(())
}
