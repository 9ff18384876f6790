//! The drivers' fuzz (see `driver_fuzz/mod.rs`) at a small fixed count with a fixed seed: no input of
//! any category panics, hangs, or ends neither in a typed error nor in a safe state. The
//! time-bounded form is `cargo run --release -p antenna-hw --example fuzz -- --only drivers`.

mod driver_fuzz;
mod fuzzing;
use driver_fuzz as fuzz;

#[test]
fn serial_streams_and_net_ft_datagrams_end_in_a_typed_error_or_a_safe_state() {
    let tallies = fuzz::run(0x5EED_0016, fuzzing::Budget::Inputs(200));
    for (name, t) in &tallies {
        assert!(t.clean(), "{name}: {t:?}");
        assert_eq!(t.inputs, 200, "{name}");
    }
    assert_eq!(tallies.len(), fuzz::CATEGORIES.len());
}
