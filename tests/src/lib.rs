//! Support shared by the integration tests. The random shader generator the differential
//! suite runs lives in the runtime ([`ppsl_runtime::fuzz`]), where `ppsl fuzz` runs it too.

use ppsl_compiler::arch::Machine;
use ppsl_compiler::arch::isa::Program;
use ppsl_runtime::geometry::Geometry;
use ppsl_runtime::machine::Simulator;
use ppsl_runtime::machine::raster::FrameLayout;

/// Runs one region's geometry-pass `program` on a fresh simulator at the region's origin and
/// reads the frame's own fields back: per array pixel, the z-buffer code and the material id
/// (what the geometry tests compare with the CPU reference).
pub fn run_geometry_region(
    geometry: &Geometry,
    k: usize,
    machine: &Machine,
    layout: &FrameLayout,
    program: &Program,
) -> (Simulator, Vec<i64>, Vec<i64>) {
    let rect = geometry.regions.rect(k);
    let mut sim = Simulator::new(machine);
    sim.set_origin(rect.x0, rect.y0);
    sim.run(program).expect("the geometry program runs");
    let read = |start: u16, bits: u16| {
        sim.read_field(u32::from(start), u32::from(bits), false)
            .expect("the frame's fields are in memory")
    };
    let depth = read(layout.depth_start, layout.depth_bits);
    let material = read(layout.material_start, layout.material_bits);
    (sim, depth, material)
}

/// `renderer`'s JIT frame and its machine frame from the microcode geometry with every pixel
/// judged, compared: the machine frame and the report (what the scene tests assert on).
pub fn microcode_against_jit(
    renderer: ppsl_runtime::Renderer,
) -> (
    ppsl_runtime::frame::machine::MachineFrame,
    ppsl_runtime::validate::scene::SceneReport,
) {
    use ppsl_runtime::api::Backend;
    use ppsl_runtime::frame::machine::{GeometrySource, MachineOptions};
    let jit = renderer.render(Backend::Jit).unwrap();
    let renderer = renderer.machine_options(MachineOptions {
        geometry: GeometrySource::Microcode,
        judge: true,
        ..MachineOptions::default()
    });
    let machine = renderer.render_machine().unwrap();
    let report = ppsl_runtime::validate::scene::compare_frames(&jit.frame, &machine);
    (machine, report)
}
