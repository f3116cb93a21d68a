//! The machine-frame benchmark: the teapot (its screen made 1280 × 1024) and the bunny with
//! Phong on the modeled Pixel-Planes 5 — the modeled frame time, frames/s and the
//! raster/shade/transfer split against the paper's figures (Phong for a whole 1280 × 1024
//! screen in 2.31 ms: 5 regions × 462 µs per renderer), and the wall time of the machine
//! render on 1 and 2 threads (best of three), with the geometry pass in microcode (its clocks
//! are the frame's raster time; the clocks per triangle follow from them).
//!
//! `cargo run --release -p ppsl-examples --example bench_machine_frame`

use std::time::Instant;

use ppsl_examples::workspace;
use ppsl_runtime::api::Renderer;
use ppsl_runtime::frame::machine::GeometrySource;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    println!("paper: Phong over a 1280×1024 screen 2.31 ms (5 regions × 462 µs per renderer)");
    for name in ["teapot", "bunny"] {
        let path = workspace().join(format!("shaders/scenes/{name}.toml"));
        let (loaded, _) = Renderer::load(&path, &[])?;
        let mut scene = loaded.scene().clone();
        scene.screen.width = 1280;
        scene.screen.height = 1024;
        let materials = loaded.materials().to_vec();
        let make = |threads: usize, source: GeometrySource| {
            Renderer::with_materials(scene.clone(), materials.clone())
                .threads(threads)
                .geometry(source)
        };
        // The geometry pass in microcode: its clocks are the raster time the frame reports.
        let source = GeometrySource::Microcode;
        for threads in [1, 2] {
            let r = make(threads, source);
            r.render_machine()?; // compiles the passes (cached for the timed runs)
            let mut best = f64::INFINITY;
            let mut last = None;
            for _ in 0..3 {
                let start = Instant::now();
                let made = r.render_machine()?;
                best = best.min(start.elapsed().as_secs_f64());
                last = Some(made);
            }
            let Some(made) = last else { continue };
            let s = &made.frame.stats;
            let Some(m) = &s.machine else { continue };
            let t = &m.time;
            if threads == 1 {
                let raster = t
                    .raster_us
                    .map_or("not modeled".to_string(), |r| format!("{r:.1} µs"));
                println!(
                    "{name}: {} triangles, 1280×1024, geometry {}, R = {} bits, G = {} bits",
                    s.triangles,
                    m.geometry.name(),
                    m.reserved_bits,
                    m.gbuffer_bits
                );
                println!(
                    "  modeled frame {:.1} µs ({:.1} frames/s, limited by the {}): raster {raster}, shade {:.1} µs, transfers {:.1} µs, enables {:.1} µs on the busiest renderer ({} regions)",
                    t.frame_us,
                    t.fps,
                    t.limit,
                    t.shade_us,
                    t.transfer_us,
                    t.select_us,
                    t.busiest_regions
                );
                println!(
                    "  graphics processors {:.1} µs, ring {:.1} µs",
                    t.gp_us, t.ring_us
                );
                for p in m.passes.iter().filter(|p| p.regions > 0) {
                    println!(
                        "  pass {}: {} clocks ({:.1} µs) per region, {} regions",
                        p.surface,
                        p.clocks,
                        p.clocks as f64 / 40.0,
                        p.regions
                    );
                }
            }
            println!("  wall, {threads} thread(s): {:.3} s", best);
        }
    }
    Ok(())
}
