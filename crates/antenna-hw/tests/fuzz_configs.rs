//! The configurations' fuzz (see `config_fuzz/mod.rs`) at a small fixed count with a fixed
//! seed: every mutated TOML text, TOML document and JSON document is refused naming its key (or
//! its line), or accepted and then built, stepped and read back; none panics or hangs. The
//! time-bounded form is `cargo run --release -p antenna-hw --example fuzz -- --only configs`.

mod config_fuzz;
mod fuzzing;

#[test]
fn mutated_configurations_are_refused_by_key_or_build_everything_a_run_builds() {
    let tallies = config_fuzz::run(0x5EED_0016, fuzzing::Budget::Inputs(150));
    for (name, t) in &tallies {
        assert!(t.clean(), "{name}: {t:?}");
        assert_eq!(t.inputs, 150, "{name}");
        // Both sides of the oracle are reached: the mutations are neither all fatal nor all
        // harmless.
        assert!(
            t.outcome("refused") > 10 && t.outcome("accepted") > 10,
            "{name}: {t:?}"
        );
    }
    assert_eq!(tallies.len(), config_fuzz::CATEGORIES.len());
}
