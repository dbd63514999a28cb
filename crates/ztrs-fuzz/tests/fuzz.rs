//! A short fixed-seed slice of the fuzz harness (`cargo xtask fuzz --minutes N` runs the same
//! generator longer): proptest's mutations of the real fixtures, and the first inputs of seed 0's
//! stream, each a clear error or a valid output in bounded time.

#![allow(clippy::unwrap_used)]

use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};
use std::sync::OnceLock;
use std::time::Duration;
use ztrs_fuzz::mutate::Mutation;
use ztrs_fuzz::{Fixtures, Input, TARGETS, Verdict, check};

/// Generous: the test build is less optimised than a release one.
const LIMIT: Duration = Duration::from_secs(30);

fn fixtures() -> &'static Fixtures {
    static FIXTURES: OnceLock<Fixtures> = OnceLock::new();
    FIXTURES.get_or_init(|| {
        let root = ztrs_testkit::repo_root();
        let scratch = std::env::temp_dir().join(format!("ztrs-fuzz-test-{}", std::process::id()));
        Fixtures::load(&root, &scratch).unwrap()
    })
}

fn mutation() -> impl Strategy<Value = Mutation> {
    (0u8..4, any::<u64>(), any::<u8>()).prop_map(|(op, at, value)| Mutation { op, at, value })
}

fn input() -> impl Strategy<Value = Input> {
    (
        0..TARGETS.len(),
        0usize..16,
        proptest::collection::vec(mutation(), 1..=3),
    )
        .prop_map(|(t, file, mutations)| Input {
            target: TARGETS[t],
            file,
            mutations,
        })
}

proptest! {
    #![proptest_config(Config {
        cases: 40,
        rng_seed: RngSeed::Fixed(0x7a74_7273),
        failure_persistence: None,
        ..Config::default()
    })]

    #[test]
    fn mutated_fixtures_give_a_clear_error_or_a_valid_output(input in input()) {
        if let Err(finding) = check(fixtures(), &input, LIMIT) {
            prop_assert!(false, "{}", finding);
        }
    }
}

#[test]
fn the_first_inputs_of_seed_0_hold_the_property() {
    let (mut accepted, mut refused) = (0, 0);
    for index in 0..30 {
        let input = Input::generate(0, index);
        match check(fixtures(), &input, LIMIT) {
            Ok(Verdict::Accepted(_)) => accepted += 1,
            Ok(Verdict::Refused(why)) => {
                eprintln!("{:?} refused: {why}", input.target);
                refused += 1
            }
            Err(finding) => panic!("input {index}: {finding}"),
        }
    }
    eprintln!("seed 0, 30 inputs: {accepted} accepted, {refused} refused with an error");
    assert!(refused > 0, "the mutations reach the readers' refusals");
}

#[test]
#[ignore = "a look at one input: ZTRS_FUZZ_INPUT=<index> of seed 0"]
fn look() {
    let index: u64 = std::env::var("ZTRS_FUZZ_INPUT").unwrap().parse().unwrap();
    let input = Input::generate(0, index);
    let (a, ext) = fixtures().original(&input);
    let (b, _) = fixtures().mutated(&input);
    std::fs::write(format!("/tmp/fuzz-original.{ext}"), a).unwrap();
    std::fs::write(format!("/tmp/fuzz-mutated.{ext}"), b).unwrap();
    eprintln!("{input:?}: {:?}", check(fixtures(), &input, LIMIT));
}
