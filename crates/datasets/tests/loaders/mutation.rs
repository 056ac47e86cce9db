use super::*;
use crate::images::weizmann_mat;
use crate::skeletons::{chain_positions, UTK_LABELS};
use crate::tables::{generic_header, generic_row};

// ---------------------------------------------------------------- every loader survives mutation

#[derive(Debug, Clone)]
enum Mutation {
    Truncate(usize),
    Flip(usize, u8),
    Insert(usize, Vec<u8>),
}

fn mutate(bytes: &[u8], mutations: &[Mutation]) -> Vec<u8> {
    let mut out = bytes.to_vec();
    for mutation in mutations {
        match mutation {
            Mutation::Truncate(at) => out.truncate(at % (out.len() + 1)),
            Mutation::Flip(at, mask) if !out.is_empty() => {
                let index = at % out.len();
                out[index] ^= mask.max(&1);
            }
            Mutation::Flip(..) => {}
            Mutation::Insert(at, garbage) => {
                let index = at % (out.len() + 1);
                out.splice(index..index, garbage.iter().copied());
            }
        }
    }
    out
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        any::<usize>().prop_map(Mutation::Truncate),
        (any::<usize>(), any::<u8>()).prop_map(|(a, m)| Mutation::Flip(a, m)),
        (
            any::<usize>(),
            proptest::collection::vec(any::<u8>(), 1..12)
        )
            .prop_map(|(a, g)| Mutation::Insert(a, g)),
    ]
}

/// Runs a parser; `Ok` or `Err` are both fine, a panic fails the property.
fn survives<T>(result: Result<T, LoadError>) -> bool {
    if let Err(error) = &result {
        // Every error renders to a message naming the file.
        assert!(!error.to_string().is_empty());
    }
    true
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, ..ProptestConfig::default() })]

    #[test]
    fn every_loader_returns_on_mutated_files(mutations in proptest::collection::vec(mutation(), 1..4)) {
        let names = Layout::KinectV2.names();
        let generic = generic_header(names) + "\n" + &generic_row("a", 1, "x", 0, 25) + "\n";
        let iris_text = "sepal_length,sepal_width,petal_length,petal_width,species\n5.1,3.5,1.4,0.2,0\n";
        let inputs: Vec<(&str, Vec<u8>)> = vec![
            ("iris", iris_text.as_bytes().to_vec()),
            ("cad60", cad60_file(2).into_bytes()),
            ("cad60-labels", cad60_labels(&[("0510160858", 2, "still", 2)]).into_bytes()),
            ("ui-prmd", ui_prmd_table(2, &chain_positions).into_bytes()),
            ("ui-prmd-gz", gzip(ui_prmd_table(2, &chain_positions).as_bytes())),
            ("msr", msr_file(2, false).into_bytes()),
            ("utk-joints", utkinect_joints(&[1, 2, 4]).into_bytes()),
            ("utk-labels", UTK_LABELS.as_bytes().to_vec()),
            ("kinect-v2", kinect_v2_file(1, 2).into_bytes()),
            ("generic", generic.into_bytes()),
            ("mat", weizmann_mat(false)),
            ("mat-z", weizmann_mat(true)),
            ("kth-sequences", b"person01_boxing_d1 frames 1-3, 4-9\n".to_vec()),
            ("manifest", b"-  a.txt\n".to_vec()),
        ];
        for (kind, bytes) in inputs {
            let bad = mutate(&bytes, &mutations);
            let ok = match kind {
                "iris" => survives(iris::parse(&bad, kind)),
                "cad60" => survives(cad60::parse_skeleton(&bad, kind)),
                "cad60-labels" => survives(cad60::parse_labels_csv(&bad, kind)),
                "ui-prmd" => survives(ui_prmd::parse_table(&bad, kind)),
                "ui-prmd-gz" => {
                    let dir = temp();
                    write(dir.path(), "ui-prmd/m01_s01_e01_positions.txt.gz", &bad);
                    write(dir.path(), "ui-prmd/m01_s01_e01_angles.txt.gz", &bytes);
                    survives(ui_prmd::load(&dir.path().join("ui-prmd")))
                }
                "msr" => survives(msr_action3d::parse_skeleton(&bad, kind)),
                "utk-joints" => survives(utkinect::parse_joints(&bad, kind)),
                "utk-labels" => survives(utkinect::parse_labels(&bad, kind)),
                "kinect-v2" => survives(kinect_v2::parse_body_csv(&bad, kind)),
                "generic" => survives(generic_csv::parse(&bad, kind, &generic_csv::Options::default())),
                "mat" | "mat-z" => {
                    let dir = temp();
                    write(dir.path(), "weizmann/classification_masks.mat", &bad);
                    survives(weizmann::load(&dir.path().join("weizmann")))
                }
                "kth-sequences" => survives(kth::parse_sequences(&bad, kind)),
                _ => survives(manifest::parse(&bad, kind)),
            };
            prop_assert!(ok, "{kind}");
        }
    }
}
