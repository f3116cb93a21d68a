use ppsl_compiler::back::jit::{JitFunction, cold_compile_ms};
fn main() {
    let mut files: Vec<_> = std::fs::read_dir("shaders")
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "ppsl"))
        .collect();
    files.sort();
    for f in files {
        let c = ppsl_compiler::compile_path(&f);
        for s in c.module.unwrap().surfaces {
            let mut best = f64::INFINITY;
            let first = cold_compile_ms(&s).unwrap();
            for _ in 0..10 {
                best = best.min(cold_compile_ms(&s).unwrap());
            }
            let ft = JitFunction::compile(&s).unwrap();
            let clif = ppsl_compiler::back::jit::clif_text(&s).unwrap();
            println!(
                "{:<16} first {:6.2} best {:6.2} ms  values {} clif lines {}",
                s.name,
                first,
                best,
                s.values.len(),
                clif.lines().count()
            );
            let _ = ft;
        }
    }
}
