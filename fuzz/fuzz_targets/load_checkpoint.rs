//! A checkpoint folder from arbitrary bytes (config.json, preprocessor_config.json, a safetensors shard and an
//! index, split at the first three 0xFF bytes): every file is refused with an error or read, never a panic, a
//! hang or an allocation beyond the files' own sizes.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let mut parts = data.splitn(4, |&b| b == 0xFF);
    let (config, pre, shard, index) = (
        parts.next().unwrap_or_default(),
        parts.next().unwrap_or_default(),
        parts.next().unwrap_or_default(),
        parts.next(),
    );
    let dir = std::env::temp_dir().join(format!("gta1-fuzz-ckpt-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("config.json"), config).unwrap();
    std::fs::write(dir.join("preprocessor_config.json"), pre).unwrap();
    std::fs::write(dir.join("model.safetensors"), shard).unwrap();
    if let Some(index) = index {
        std::fs::write(dir.join("model.safetensors.index.json"), index).unwrap();
    }
    let _ = gta1::model::config::CheckpointFiles::open(&dir);
    if let Ok(files) = gta1::model::weights::weight_files(&dir) {
        let _ = gta1::model::weights::tensor_infos(&files);
    }
});
