//! Benchmark dataset formats (`docs/benchmarks.md`): ScreenSpot v1/v2 (`[x, y, w, h]`, split = file),
//! ScreenSpot-Pro (`annotations/*.json`, `[x1, y1, x2, y2]`), OSWorld-G (bbox/polygon/refusal, categories).

use super::score::Target;
use crate::error::{Error, Result};
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Format {
    Screenspot,
    ScreenspotV2,
    ScreenspotPro,
    OsworldG,
}

impl std::str::FromStr for Format {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        Ok(match s {
            "screenspot" => Format::Screenspot,
            "screenspot-v2" => Format::ScreenspotV2,
            "screenspot-pro" => Format::ScreenspotPro,
            "osworld-g" => Format::OsworldG,
            other => return Err(format!("unknown format `{other}`: use auto, screenspot, screenspot-v2, screenspot-pro or osworld-g")),
        })
    }
}

/// Answer-reading rules of an official scoring script beyond the shared ones.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct AnswerRules {
    /// A point whose coordinates both lie in [0, 1] is relative to the image (OSWorld-G).
    pub relative_if_unit: bool,
    /// An answer without a point is scored as the point (0, 0) (OSWorld-G); it still counts as wrong format.
    pub unparseable_as_origin: bool,
    /// The size the box is given in (ScreenSpot-Pro's `img_size`): the box is normalised by it and the point by
    /// the size of the image actually read, which differ on mirrors that ship resized images.
    pub box_frame: Option<(f64, f64)>,
}

/// One benchmark item.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    /// How the official script of this benchmark reads answers.
    pub rules: AnswerRules,
    /// Unique within the dataset (the dataset's id, or file + index).
    pub id: String,
    pub image: PathBuf,
    pub instruction: String,
    pub target: Target,
    /// Slice labels: split, ui_type (text|icon), group, application, platform, data_source.
    pub labels: BTreeMap<String, String>,
    /// OSWorld-G categories (an item may be in several).
    pub categories: Vec<String>,
}

#[derive(Debug, Clone)]
pub struct Dataset {
    pub format: Format,
    /// OSWorld-G with the refined instructions (`OSWorld-G_refined.json`).
    pub refined: bool,
    pub samples: Vec<Sample>,
}

fn bad(path: &Path, msg: impl std::fmt::Display) -> Error {
    Error::Input(format!("{}: {msg}", path.display()))
}

/// A dataset's JSON file (the user's own files, not a checkpoint's: read as they are).
fn read_dataset_json(path: &Path) -> Result<Value> {
    let text = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    serde_json::from_slice(&text).map_err(|e| bad(path, format!("not valid JSON: {e}")))
}

fn read_list(path: &Path) -> Result<Vec<Value>> {
    match read_dataset_json(path)? {
        Value::Array(a) => Ok(a),
        _ => Err(bad(path, "expected a JSON list of samples")),
    }
}

fn nums(v: &Value) -> Option<Vec<f64>> {
    v.as_array()?.iter().map(Value::as_f64).collect()
}

fn s(v: &Value, k: &str) -> Option<String> {
    v.get(k).and_then(Value::as_str).map(String::from)
}

/// Guesses the format of a file from its first record, or of a directory from its files.
pub fn detect(path: &Path) -> Result<Format> {
    if path.is_dir() {
        if path.join("annotations").is_dir() {
            return Ok(Format::ScreenspotPro);
        }
        let names: Vec<String> = std::fs::read_dir(path)
            .map_err(|e| Error::io(path, e))?
            .filter_map(|e| e.ok().map(|e| e.file_name().to_string_lossy().to_string()))
            .collect();
        let v2: Vec<&String> = names
            .iter()
            .filter(|n| is_screenspot_file(n, true))
            .collect();
        let v1: Vec<&String> = names
            .iter()
            .filter(|n| is_screenspot_file(n, false))
            .collect();
        match (v1.is_empty(), v2.is_empty()) {
            (false, false) => {
                return Err(bad(
                    path,
                    format!(
                        "holds both ScreenSpot v1 files ({}) and ScreenSpot-v2 files ({}); choose with \
                         --format screenspot or --format screenspot-v2",
                        v1.iter().map(|s| s.as_str()).collect::<Vec<_>>().join(", "),
                        v2.iter().map(|s| s.as_str()).collect::<Vec<_>>().join(", ")
                    ),
                ))
            }
            (true, false) => return Ok(Format::ScreenspotV2),
            (false, true) => return Ok(Format::Screenspot),
            (true, true) => {}
        }
        if names
            .iter()
            .any(|n| n.starts_with("OSWorld-G") && n.ends_with(".json"))
            || path.join("benchmark").is_dir()
        {
            return Ok(Format::OsworldG);
        }
        return Err(bad(path, "no known benchmark files here (screenspot_*.json, annotations/, OSWorld-G*.json); pass --format"));
    }
    let list = read_list(path)?;
    let first = list
        .first()
        .ok_or_else(|| bad(path, "the dataset is empty"))?;
    if first.get("box_type").is_some() && first.get("box_coordinates").is_some() {
        Ok(Format::OsworldG)
    } else if first.get("ui_type").is_some() || first.get("group").is_some() {
        Ok(Format::ScreenspotPro)
    } else if first.get("img_filename").is_some() && first.get("bbox").is_some() {
        let name = path.file_name().unwrap_or_default().to_string_lossy();
        Ok(if name.contains("v2") {
            Format::ScreenspotV2
        } else {
            Format::Screenspot
        })
    } else {
        Err(bad(path, "the records match no known format (ScreenSpot v1/v2, ScreenSpot-Pro, OSWorld-G); pass --format"))
    }
}

/// Loads a dataset file or directory. `images` overrides where image paths are resolved from.
pub fn load(path: &Path, format: Option<Format>, images: Option<&Path>) -> Result<Dataset> {
    let format = match format {
        Some(f) => f,
        None => detect(path)?,
    };
    let samples = match format {
        Format::Screenspot => load_screenspot(path, images, false)?,
        Format::ScreenspotV2 => load_screenspot(path, images, true)?,
        Format::ScreenspotPro => load_pro(path, images)?,
        Format::OsworldG => load_osworld(path, images)?,
    };
    let refined = format == Format::OsworldG && path.to_string_lossy().contains("refined");
    Ok(Dataset {
        format,
        refined,
        samples,
    })
}

fn split_of(file: &Path) -> String {
    let stem = file
        .file_stem()
        .unwrap_or_default()
        .to_string_lossy()
        .to_string();
    stem.trim_start_matches("screenspot_")
        .trim_end_matches("_v2")
        .to_string()
}

/// `screenspot_<split>_v2.json` (v2) or `screenspot_<split>.json` (v1).
fn is_screenspot_file(name: &str, v2: bool) -> bool {
    name.starts_with("screenspot_") && name.ends_with(".json") && name.ends_with("_v2.json") == v2
}

fn load_screenspot(path: &Path, images: Option<&Path>, v2: bool) -> Result<Vec<Sample>> {
    let (files, dir) = if path.is_dir() {
        // A folder may hold both versions: only the asked one's files are read.
        let mut f: Vec<PathBuf> = std::fs::read_dir(path)
            .map_err(|e| Error::io(path, e))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| {
                is_screenspot_file(&p.file_name().unwrap_or_default().to_string_lossy(), v2)
            })
            .collect();
        f.sort();
        (f, path.to_path_buf())
    } else {
        (
            vec![path.to_path_buf()],
            path.parent().unwrap_or(Path::new(".")).to_path_buf(),
        )
    };
    let image_dir = match images {
        Some(d) => d.to_path_buf(),
        None => ["screenspotv2_image", "screenspot_imgs", "images"]
            .iter()
            .map(|d| dir.join(d))
            .find(|d| d.is_dir())
            .unwrap_or_else(|| dir.clone()),
    };
    let mut out = Vec::new();
    for file in files {
        let split = split_of(&file);
        let stem = file
            .file_stem()
            .unwrap_or_default()
            .to_string_lossy()
            .to_string();
        for (i, r) in read_list(&file)?.iter().enumerate() {
            let bbox = r
                .get("bbox")
                .and_then(nums)
                .filter(|b| b.len() == 4)
                .ok_or_else(|| bad(&file, format!("record {i}: bbox must be [x, y, w, h]")))?;
            let name = s(r, "img_filename")
                .ok_or_else(|| bad(&file, format!("record {i}: no img_filename")))?;
            let mut labels = BTreeMap::new();
            labels.insert("split".into(), split.clone());
            labels.insert("ui_type".into(), s(r, "data_type").unwrap_or_default());
            if let Some(src) = s(r, "data_source") {
                labels.insert("data_source".into(), src);
            }
            out.push(Sample {
                rules: AnswerRules::default(),
                // The file stem keeps ids unique across files (and across v1/v2 files of one split).
                id: format!("{stem}/{i}"),
                image: image_dir.join(name),
                instruction: s(r, "instruction").unwrap_or_default(),
                target: Target::Box {
                    x1: bbox[0],
                    y1: bbox[1],
                    x2: bbox[0] + bbox[2],
                    y2: bbox[1] + bbox[3],
                },
                labels,
                categories: vec![],
            });
        }
    }
    Ok(out)
}

fn load_pro(path: &Path, images: Option<&Path>) -> Result<Vec<Sample>> {
    let (files, root) = if path.is_dir() {
        let ann = path.join("annotations");
        let mut f: Vec<PathBuf> = std::fs::read_dir(&ann)
            .map_err(|e| Error::io(&ann, e))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "json"))
            .collect();
        f.sort();
        (f, path.to_path_buf())
    } else {
        let root = path
            .parent()
            .and_then(Path::parent)
            .unwrap_or(Path::new("."))
            .to_path_buf();
        (vec![path.to_path_buf()], root)
    };
    let image_dir = images
        .map(Path::to_path_buf)
        .unwrap_or_else(|| root.join("images"));
    let mut out = Vec::new();
    for file in files {
        let stem = file
            .file_stem()
            .unwrap_or_default()
            .to_string_lossy()
            .to_string();
        for (i, r) in read_list(&file)?.iter().enumerate() {
            let b = r
                .get("bbox")
                .and_then(nums)
                .filter(|b| b.len() == 4)
                .ok_or_else(|| bad(&file, format!("record {i}: bbox must be [x1, y1, x2, y2]")))?;
            let name = s(r, "img_filename")
                .ok_or_else(|| bad(&file, format!("record {i}: no img_filename")))?;
            let mut labels = BTreeMap::new();
            for (k, key) in [
                ("ui_type", "ui_type"),
                ("group", "group"),
                ("application", "application"),
                ("platform", "platform"),
            ] {
                labels.insert(k.to_string(), s(r, key).unwrap_or_default());
            }
            let id = r
                .get("id")
                .map(|v| {
                    v.as_str()
                        .map(String::from)
                        .unwrap_or_else(|| v.to_string())
                })
                .unwrap_or_else(|| format!("{stem}/{i}"));
            let box_frame = r
                .get("img_size")
                .and_then(nums)
                .filter(|s| s.len() == 2 && s[0] > 0.0 && s[1] > 0.0)
                .map(|s| (s[0], s[1]));
            out.push(Sample {
                rules: AnswerRules {
                    box_frame,
                    ..Default::default()
                },
                id,
                image: image_dir.join(name),
                instruction: s(r, "instruction").unwrap_or_default(),
                target: Target::Box {
                    x1: b[0],
                    y1: b[1],
                    x2: b[2],
                    y2: b[3],
                },
                labels,
                categories: vec![],
            });
        }
    }
    Ok(out)
}

fn load_osworld(path: &Path, images: Option<&Path>) -> Result<Vec<Sample>> {
    let file = if path.is_dir() {
        let base = if path.join("benchmark").is_dir() {
            path.join("benchmark")
        } else {
            path.to_path_buf()
        };
        base.join("OSWorld-G.json")
    } else {
        path.to_path_buf()
    };
    let dir = file.parent().unwrap_or(Path::new(".")).to_path_buf();
    let image_dir = images
        .map(Path::to_path_buf)
        .unwrap_or_else(|| dir.join("images"));
    // classification_result.json: {"classified": {category: [ids]}} when present.
    let mut cats: BTreeMap<String, Vec<String>> = BTreeMap::new();
    let cpath = dir.join("classification_result.json");
    if cpath.exists() {
        let v = read_dataset_json(&cpath)?;
        if let Some(obj) = v.get("classified").and_then(Value::as_object) {
            for (cat, entries) in obj {
                for e in entries.as_array().into_iter().flatten() {
                    // The released file lists objects with an "id"; bare id strings are accepted too.
                    let id = e.get("id").unwrap_or(e);
                    let id = id
                        .as_str()
                        .map(String::from)
                        .unwrap_or_else(|| id.to_string());
                    let list = cats.entry(id).or_default();
                    // A repeated id is counted once in its category.
                    if !list.contains(cat) {
                        list.push(cat.clone());
                    }
                }
            }
        }
    }
    let mut out = Vec::new();
    for (i, r) in read_list(&file)?.iter().enumerate() {
        let id = r
            .get("id")
            .map(|v| {
                v.as_str()
                    .map(String::from)
                    .unwrap_or_else(|| v.to_string())
            })
            .unwrap_or_else(|| i.to_string());
        let coords = r.get("box_coordinates").and_then(nums).unwrap_or_default();
        let target = match s(r, "box_type").as_deref() {
            Some("bbox") if coords.len() == 4 => Target::Box {
                x1: coords[0],
                y1: coords[1],
                x2: coords[0] + coords[2],
                y2: coords[1] + coords[3],
            },
            Some("polygon") if coords.len() >= 6 && coords.len() % 2 == 0 => Target::Polygon {
                points: coords.chunks(2).map(|p| (p[0], p[1])).collect(),
            },
            Some("refusal") => Target::Refusal,
            other => {
                return Err(bad(
                    &file,
                    format!(
                        "record {i} ({id}): box_type {other:?} with {} coordinates",
                        coords.len()
                    ),
                ))
            }
        };
        let name =
            s(r, "image_path").ok_or_else(|| bad(&file, format!("record {i}: no image_path")))?;
        let mut labels = BTreeMap::new();
        labels.insert("box_type".into(), s(r, "box_type").unwrap_or_default());
        let mut categories = cats.get(&id).cloned().unwrap_or_default();
        if target == Target::Refusal && !categories.iter().any(|c| c == "refusal") {
            categories.push("refusal".into());
        }
        if categories.is_empty() {
            categories.push("unclassified".into());
        }
        out.push(Sample {
            rules: AnswerRules {
                relative_if_unit: true,
                unparseable_as_origin: true,
                box_frame: None,
            },
            id,
            image: image_dir.join(name),
            instruction: s(r, "instruction").unwrap_or_default(),
            target,
            labels,
            categories,
        });
    }
    Ok(out)
}
