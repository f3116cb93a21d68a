fn main() {
    let path = std::env::args().nth(1).unwrap();
    let c = ppsl_compiler::compile_path(&path);
    for s in c.module.unwrap().surfaces {
        if std::env::args().nth(2).as_deref() == Some("clif") {
            println!("{}", ppsl_compiler::back::jit::clif_text(&s).unwrap());
        } else {
            println!(
                "{}",
                ppsl_compiler::back::jit::machine_code_text(&s).unwrap()
            );
        }
    }
}
