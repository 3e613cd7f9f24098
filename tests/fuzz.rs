//! A quick run of the parser fuzzer (the full million: `cargo run --release --example fuzz_parsers`).

#[path = "fuzz_gen.rs"]
mod fuzz_gen;

#[test]
fn parsers_never_panic_on_twenty_thousand_generated_inputs() {
    let g = fuzz_gen::graph();
    let mut inputs = fuzz_gen::Inputs::new(7);
    std::panic::set_hook(Box::new(|_| {}));
    for i in 0..20_000 {
        let text = inputs.next_input();
        if let Err(msg) = fuzz_gen::run_parsers(&text, &g) {
            let _ = std::panic::take_hook();
            panic!("input {i} panicked ({msg}): {text:?}");
        }
    }
    let _ = std::panic::take_hook();
}
