//! The MJCF importer on any text (written to a file of its own, as the
//! importer reads files): every refusal is one line that names a file and a
//! line, nothing panics or overflows the stack, and a model it accepts has
//! finite poses at its zero configuration.
#![no_main]

use std::path::PathBuf;
use std::sync::OnceLock;

use libfuzzer_sys::fuzz_target;
use trident::kinematics::{forward_kinematics, KinData};
use trident::{load_mjcf, MjcfError, MjcfOptions};

/// The file each input is written to, in a folder of this process's own.
fn file() -> &'static PathBuf {
    static FILE: OnceLock<PathBuf> = OnceLock::new();
    FILE.get_or_init(|| {
        let dir = std::env::temp_dir().join(format!("trident-fuzz-mjcf-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("a temporary folder");
        dir.join("robot.xml")
    })
}

fuzz_target!(|data: &[u8]| {
    let path = file();
    std::fs::write(path, data).expect("the input written");
    match load_mjcf(path, &MjcfOptions::default()) {
        Err(e) => {
            let message = e.to_string();
            assert!(!message.contains('\n'), "a refusal in more than one line: {message:?}");
            if let MjcfError::Invalid { line, .. } = e {
                assert!(line >= 1, "a refusal at line 0: {message:?}");
            }
        }
        Ok(robot) => {
            let model = &robot.model;
            let mut kin = KinData::new(model);
            forward_kinematics(model, &mut kin, &vec![0.0; model.nq()]);
            for f in model.frame_ids() {
                let pose = kin.frame_pose(f);
                assert!(
                    pose.translation.iter().chain(pose.rotation.iter()).all(|x| x.is_finite()),
                    "frame {} at zero: {pose:?}",
                    model.frame(f).name
                );
            }
        }
    }
});
