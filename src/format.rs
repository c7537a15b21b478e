//! Numbers as penumbra prints them, the same in the window and on the command line.

/// A count as the status bar and the command line print it: "950", "12.3 k", "40.1 M",
/// "1.20 G".
pub fn count(n: u64) -> String {
    let x = n as f64;
    if n < 1_000 {
        n.to_string()
    } else if n < 1_000_000 {
        format!("{:.1} k", x / 1e3)
    } else if n < 1_000_000_000 {
        format!("{:.1} M", x / 1e6)
    } else {
        format!("{:.2} G", x / 1e9)
    }
}
