//! The 2D runs' fingerprints: every built-in SPH scene under every solver, kernel and wall rule,
//! stepped a few frames, hashed (saved state, metrics, both looks' draw data). The goldens
//! compare frames within a tolerance, so a change that moves the physics by a few bits passes
//! them; this test does not. A change that alters the 2D results on purpose updates the table
//! here, and its commit says why and by how much the runs moved.

#[cfg(test)]
mod tests {
    use crate::draw::DrawData;
    use crate::scene::{KernelSet, Look, Scene, SolverKind, WallRule};
    use crate::sim::Simulation;
    use crate::sim::sph::SphSim;
    use crate::sim::sph::dim::D2;

    /// `name solver kernel walls` → CRC-32 of the run's bytes, recorded on the tree before the
    /// SPH core was made generic over the dimension (bf2637b).
    const RECORDED: &[(&str, u32)] = &[
        ("sph-falling-square Wcsph Wendland Particles", 0xc4a4dbc0),
        ("sph-falling-square Wcsph Wendland Slip", 0xdeea26e2),
        ("sph-falling-square Wcsph Spiky Particles", 0xcf2c5cd8),
        ("sph-falling-square Wcsph Spiky Slip", 0x06a1697f),
        ("sph-falling-square Wcsph Muller Particles", 0x354d26f0),
        ("sph-falling-square Wcsph Muller Slip", 0x746065ba),
        ("sph-falling-square Dfsph Wendland Particles", 0x111de869),
        ("sph-falling-square Dfsph Wendland Slip", 0x3ef885cb),
        ("sph-falling-square Dfsph Spiky Particles", 0x5713a136),
        ("sph-falling-square Dfsph Spiky Slip", 0x0390d6bf),
        ("sph-falling-square Dfsph Muller Particles", 0x2a3f84aa),
        ("sph-falling-square Dfsph Muller Slip", 0x6633be43),
        ("sph-dam-break Wcsph Wendland Particles", 0x5a43f86c),
        ("sph-dam-break Wcsph Wendland Slip", 0x83782e64),
        ("sph-dam-break Wcsph Spiky Particles", 0xf0a06a60),
        ("sph-dam-break Wcsph Spiky Slip", 0x7c1290cf),
        ("sph-dam-break Wcsph Muller Particles", 0x8aabf42e),
        ("sph-dam-break Wcsph Muller Slip", 0xe37c94d2),
        ("sph-dam-break Dfsph Wendland Particles", 0x15456116),
        ("sph-dam-break Dfsph Wendland Slip", 0x57b29728),
        ("sph-dam-break Dfsph Spiky Particles", 0x4712da0d),
        ("sph-dam-break Dfsph Spiky Slip", 0xaa097a19),
        ("sph-dam-break Dfsph Muller Particles", 0xe0759c04),
        ("sph-dam-break Dfsph Muller Slip", 0x11f3a241),
        ("sph-emitter Wcsph Wendland Particles", 0xd64295f9),
        ("sph-emitter Wcsph Wendland Slip", 0xfbf8efaf),
        ("sph-emitter Wcsph Spiky Particles", 0x05fdcbdd),
        ("sph-emitter Wcsph Spiky Slip", 0x5f63bf50),
        ("sph-emitter Wcsph Muller Particles", 0xc0b3ae91),
        ("sph-emitter Wcsph Muller Slip", 0xcc7c68df),
        ("sph-emitter Dfsph Wendland Particles", 0x5fadc057),
        ("sph-emitter Dfsph Wendland Slip", 0x155e557c),
        ("sph-emitter Dfsph Spiky Particles", 0x8f2cb751),
        ("sph-emitter Dfsph Spiky Slip", 0xbfd66346),
        ("sph-emitter Dfsph Muller Particles", 0xf0261b83),
        ("sph-emitter Dfsph Muller Slip", 0x5d41ad4b),
        ("sph-dam-break Wcsph at 0.01", 0xe3dcd026),
        ("sph-dam-break Dfsph at 0.01", 0x390b5485),
    ];

    fn fingerprint(
        name: &str,
        solver: SolverKind,
        kernel: KernelSet,
        walls: WallRule,
        coarse: bool,
    ) -> u32 {
        let mut c = Scene::load(name).unwrap().sph().cloned().unwrap();
        (c.solver, c.kernel, c.walls) = (solver, kernel, walls);
        // Coarse, so 36 runs take a few seconds; the emitter keeps its spacing (its rate is
        // bounded by it) and emits within these steps.
        if coarse && name != "sph-emitter" {
            c.spacing = 0.02;
        }
        let mut sim = SphSim::<D2>::new(&c);
        let mut bytes = Vec::new();
        for _ in 0..4 {
            for _ in 0..3 {
                sim.step().unwrap();
            }
            sim.end_frame().unwrap();
            bytes.extend(sim.save_state());
            for (key, value) in sim.metrics() {
                bytes.extend(key.as_bytes());
                bytes.extend(value.to_le_bytes());
            }
        }
        for look in [Look::Particles, Look::Liquid] {
            sim.cfg.look = Some(look);
            let mut d = DrawData::default();
            sim.draw(&mut d);
            bytes.extend(format!("{d:?}").as_bytes());
        }
        crc32fast::hash(&bytes)
    }

    #[test]
    fn the_2d_runs_are_the_recorded_ones() {
        let mut got = Vec::new();
        for name in ["sph-falling-square", "sph-dam-break", "sph-emitter"] {
            for solver in [SolverKind::Wcsph, SolverKind::Dfsph] {
                for kernel in [KernelSet::Wendland, KernelSet::Spiky, KernelSet::Muller] {
                    for walls in [WallRule::Particles, WallRule::Slip] {
                        let key = format!("{name} {solver:?} {kernel:?} {walls:?}");
                        got.push((key, fingerprint(name, solver, kernel, walls, true)));
                    }
                }
            }
        }
        // At the scene's own spacing (1,600 particles) the passes run in parallel.
        for solver in [SolverKind::Wcsph, SolverKind::Dfsph] {
            let (kernel, walls) = (KernelSet::Wendland, WallRule::Particles);
            let key = format!("sph-dam-break {solver:?} at 0.01");
            let h = fingerprint("sph-dam-break", solver, kernel, walls, false);
            got.push((key, h));
        }
        let table: String = got
            .iter()
            .map(|(k, h)| format!("        (\"{k}\", 0x{h:08x}),\n"))
            .collect();
        let recorded: Vec<(String, u32)> =
            RECORDED.iter().map(|(k, h)| (k.to_string(), *h)).collect();
        assert!(
            got == recorded,
            "the 2D SPH runs changed; if on purpose, the table is now:\n{table}"
        );
    }
}
