//! The bench's CSV (`bench.csv`), written and read with the `csv` crate from [`BenchRow`]'s
//! serde fields: one header, one row per measured image.

use super::BenchRow;

/// The rows as CSV text, with a header.
pub fn csv(rows: &[BenchRow]) -> Result<String, String> {
    let mut w = ::csv::Writer::from_writer(Vec::new());
    for r in rows {
        w.serialize(r).map_err(|e| e.to_string())?;
    }
    let bytes = w.into_inner().map_err(|e| e.to_string())?;
    String::from_utf8(bytes).map_err(|e| e.to_string())
}

/// Rows from CSV text as [`csv`] writes it (older files without the `penumbra_rel_rmse` or
/// `mode` columns load too).
pub fn parse_csv(text: &str) -> Result<Vec<BenchRow>, String> {
    let mut r = ::csv::Reader::from_reader(text.as_bytes());
    r.deserialize()
        .enumerate()
        .map(|(k, row)| row.map_err(|e| format!("row {}: {e}", k + 1)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bench::tests::row;

    #[test]
    fn rows_round_trip_exactly_and_old_files_load() {
        let mut rows = vec![row(0.1234567, 1000, 0.0123, false), row(2.5, 7, 1e-9, true)];
        rows[1].scene = "a \"quoted\", odd name".into();
        rows[0].penumbra_rel_rmse = 0.25;
        let text = csv(&rows).expect("writes");
        assert!(text.starts_with(
            "scene,model,sampler,intersector,spp,light_samples,seconds,rays,rel_rmse,penumbra_rel_rmse,mode,gi\n"
        ));
        let back = parse_csv(&text).expect("reads");
        assert_eq!(back[0], rows[0]);
        assert!(back[1].penumbra_rel_rmse.is_nan());
        assert_eq!(
            BenchRow {
                penumbra_rel_rmse: 0.0,
                ..back[1].clone()
            },
            BenchRow {
                penumbra_rel_rmse: 0.0,
                ..rows[1].clone()
            }
        );
        // A file of the first bench version: no penumbra or mode column.
        let old = "scene,model,sampler,intersector,spp,light_samples,seconds,rays,rel_rmse\n\
                   \"seed\",physical,sobol,watertight,1,4,0.5,100,0.01\n";
        let rows = parse_csv(old).expect("old file");
        assert!(rows[0].penumbra_rel_rmse.is_nan() && !rows[0].naive);
        assert!(parse_csv("scene,model\nx,quantum\n").is_err());
    }
}
