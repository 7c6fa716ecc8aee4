//! `dgor-gpu eval --lrc-mask`: the metrics over the left-right-consistent and the inconsistent
//! stereo pixels, for the prediction and the coarse map, in the table and in the JSON. No GPU.

mod cli_common;

use std::path::{Path, PathBuf};

use cli_common::{dgor, run};
use dgor_gpu::io::openexr::encode_exr;
use dgor_gpu::io::pfm::encode_pfm;

const W: usize = 4;
const H: usize = 2;

/// Ground truth 10 px everywhere; the first row is consistent. The prediction is off by 1 px on
/// consistent pixels and by 5 px on the others; the coarse map by 0.5 px and by 10 px.
struct Case {
    dir: tempfile::TempDir,
}

impl Case {
    fn new() -> Self {
        let case = Self {
            dir: tempfile::tempdir().unwrap(),
        };
        let consistent = |k: usize| k < W;
        let map = |inside: f32, outside: f32| -> Vec<f32> {
            (0..W * H)
                .map(|k| if consistent(k) { inside } else { outside })
                .collect()
        };
        case.write("gt.pfm", encode_pfm(W, H, &[10.0; W * H]));
        case.write("pred.pfm", encode_pfm(W, H, &map(11.0, 15.0)));
        case.write("coarse.pfm", encode_pfm(W, H, &map(10.5, 20.0)));
        // Non-zero = consistent, whatever the sign; the EXR mask says the same as the PFM one.
        case.write("lrc.pfm", encode_pfm(W, H, &map(1.0, 0.0)));
        case.write("lrc.exr", encode_exr(W, H, &map(-2.0, 0.0)).unwrap());
        case
    }

    fn write(&self, name: &str, bytes: Vec<u8>) {
        std::fs::write(self.path(name), bytes).unwrap();
    }

    fn path(&self, name: &str) -> PathBuf {
        self.dir.path().join(name)
    }

    fn eval(&self, lrc: &str, json: bool) -> String {
        let file = |name: &str| -> PathBuf { self.path(name) };
        let mut cmd = dgor();
        cmd.arg("eval")
            .arg("--pred")
            .arg(file("pred.pfm"))
            .arg("--gt")
            .arg(file("gt.pfm"))
            .arg("--coarse")
            .arg(file("coarse.pfm"))
            .arg("--lrc-mask")
            .arg(file(lrc));
        if json {
            cmd.arg("--json");
        }
        let (code, stdout, stderr) = run(&mut cmd);
        assert_eq!(code, 0, "eval --lrc-mask {lrc} failed:\n{stderr}");
        stdout
    }
}

fn assert_close(got: &serde_json::Value, want: f64, what: &str) {
    let got = got
        .as_f64()
        .unwrap_or_else(|| panic!("{what}: not a number"));
    assert!(
        (got - want).abs() < 1e-9,
        "{what}: {got}, expected {want} (tolerance 1e-9)"
    );
}

#[test]
fn lrc_mask_splits_the_metrics_in_json_and_table() {
    let case = Case::new();
    for lrc in ["lrc.pfm", "lrc.exr"] {
        let stdout = case.eval(lrc, true);
        let report: serde_json::Value = serde_json::from_str(&stdout)
            .unwrap_or_else(|e| panic!("{lrc}: bad JSON ({e}): {stdout}"));
        let mask_path = case.path(lrc).display().to_string();
        assert_eq!(report["lrc_mask"], mask_path.as_str(), "{stdout}");
        // (map, region, pixels, EPE, Bad3 %)
        let expected = [
            ("pred", "all", 8, 3.0, 50.0),
            ("pred", "lrc_consistent", 4, 1.0, 0.0),
            ("pred", "lrc_inconsistent", 4, 5.0, 100.0),
            ("coarse", "all", 8, 5.25, 50.0),
            ("coarse", "lrc_consistent", 4, 0.5, 0.0),
            ("coarse", "lrc_inconsistent", 4, 10.0, 100.0),
        ];
        for (map, region, pixels, epe, bad3) in expected {
            let entry = &report["results"][map][region];
            let what = format!("{lrc}: {map} {region}");
            assert_eq!(entry["evaluated"], pixels, "{what}: {entry}");
            assert_eq!(entry["scored"], pixels, "{what}: {entry}");
            assert_close(&entry["epe_px"], epe, &format!("{what} EPE"));
            assert_close(&entry["bad3_percent"], bad3, &format!("{what} Bad3"));
        }
        assert!(report["results"]["pred"].get("mask").is_none(), "{stdout}");
    }

    let table = case.eval("lrc.pfm", false);
    let row = |map: &str, region: &str| -> Vec<String> {
        table
            .lines()
            .find(|l| {
                let cells: Vec<&str> = l.split_whitespace().collect();
                cells.len() > 2 && cells[0] == map && cells[1] == region
            })
            .unwrap_or_else(|| panic!("no {map} {region} row:\n{table}"))
            .split_whitespace()
            .map(str::to_string)
            .collect()
    };
    // map, region, evaluated, density, EPE, Bad3, RMSE
    assert_eq!(row("pred", "lrc")[2..6], ["4", "100.0%", "1.000", "0.00"]);
    assert_eq!(
        row("pred", "no-lrc")[2..6],
        ["4", "100.0%", "5.000", "100.00"]
    );
    assert_eq!(row("coarse", "lrc")[2..6], ["4", "100.0%", "0.500", "0.00"]);
    assert_eq!(
        row("coarse", "no-lrc")[2..6],
        ["4", "100.0%", "10.000", "100.00"]
    );
}

#[test]
fn an_lrc_mask_of_another_size_is_an_input_error() {
    let case = Case::new();
    case.write("small.pfm", encode_pfm(2, 2, &[1.0; 4]));
    let (code, _, stderr) = run(dgor()
        .arg("eval")
        .arg("--pred")
        .arg(case.path("pred.pfm"))
        .arg("--gt")
        .arg(case.path("gt.pfm"))
        .arg("--lrc-mask")
        .arg(case.path("small.pfm")));
    assert_eq!(code, 2, "{stderr}");
    let shown = Path::new(&case.path("small.pfm")).display().to_string();
    assert!(
        stderr.contains(&shown) && stderr.contains("size mismatch"),
        "{stderr}"
    );
}
