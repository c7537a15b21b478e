use super::*;

#[test]
fn small_run_is_clean() {
    let cfg = StressConfig {
        rays: 20_000,
        seed: 3,
        threads: 2,
    };
    let r = run(&cfg);
    eprintln!("{}", r.table());
    assert_eq!(r.failures(), Vec::<String>::new());
}
