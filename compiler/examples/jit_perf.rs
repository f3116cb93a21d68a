use ppsl_compiler::back::jit::*;
use ppsl_compiler::interp::NoTextures;
use ppsl_compiler::ir::binding::{Binding, specialize};
use std::time::Instant;
fn main() {
    let c = ppsl_compiler::compile_path("shaders/phong.ppsl");
    let s = c.module.unwrap().surfaces.remove(0);
    let b = Binding::new(&s, &[]).unwrap();
    let sp = specialize(&s, &b);
    let f = JitFunction::compile(&s).unwrap();
    let g = JitFunction::compile(&sp).unwrap();
    let n = 1280 * 1024;
    let planes = phong_gbuffer(n, 7);
    let inputs: Vec<&[f32]> = planes.iter().map(Vec::as_slice).collect();
    let uf = f.uniforms(&b).unwrap();
    let bg = Binding::new(&sp, &[]).unwrap();
    let ug = g.uniforms(&bg).unwrap();
    let u = phong_uniforms(&s, &b).unwrap();
    let mut out = vec![0f32; n];
    let mut best = [f64::INFINITY; 3];
    for _ in 0..20 {
        let t = Instant::now();
        f.run(&uf, &inputs, &mut [&mut out], &NoTextures).unwrap();
        best[0] = best[0].min(t.elapsed().as_secs_f64());
        let t = Instant::now();
        g.run(&ug, &inputs, &mut [&mut out], &NoTextures).unwrap();
        best[1] = best[1].min(t.elapsed().as_secs_f64());
        let t = Instant::now();
        phong_native(
            [inputs[0], inputs[1], inputs[2]],
            inputs[3],
            inputs[4],
            std::hint::black_box(&mut out),
            std::hint::black_box(&u),
        );
        best[2] = best[2].min(t.elapsed().as_secs_f64());
    }
    println!(
        "generic {:.1}  specialized {:.1}  native {:.1} Mpix/s",
        n as f64 / best[0] / 1e6,
        n as f64 / best[1] / 1e6,
        n as f64 / best[2] / 1e6
    );
}
