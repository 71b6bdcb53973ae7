//! Prompt rendering and input_ids against transformers' processor with the real Qwen2.5-VL tokenizer
//! (spec §2; references in tests/fixtures/prompts_real_tokenizer.json).

mod common;

use common::*;
use gta1::prompt::{find_chat_template, Content, ContentPart, Message, PromptBuilder};

fn real_builder() -> PromptBuilder {
    PromptBuilder::from_dir(&test_data().join("qwen2.5-vl-tokenizer"), 151_655).unwrap()
}

#[test]
fn input_ids_match_transformers_with_the_real_tokenizer() {
    let b = real_builder();
    let cases = read_json(&fixtures().join("prompts_real_tokenizer.json"));
    for (name, case) in cases.as_object().unwrap() {
        let messages = messages_from_json(&case["messages"]);
        let tokens: Vec<usize> = case["image_grid_thw"]
            .as_array()
            .unwrap()
            .iter()
            .map(|g| {
                g.as_array()
                    .unwrap()
                    .iter()
                    .map(|x| x.as_u64().unwrap() as usize)
                    .product::<usize>()
                    / 4
            })
            .collect();
        let enc = b.encode(&messages, &tokens).unwrap();
        assert_eq!(
            enc.text,
            case["text"].as_str().unwrap(),
            "{name}: rendered text"
        );
        let want: Vec<u32> = case["input_ids"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_u64().unwrap() as u32)
            .collect();
        assert_eq!(enc.input_ids.len(), want.len(), "{name}: length");
        assert_eq!(enc.input_ids, want, "{name}: input_ids");
    }
}

#[test]
fn default_system_prompt_prefix_has_the_known_ids() {
    let b = real_builder();
    let m = [Message::parts(
        "user",
        vec![
            ContentPart::Image,
            ContentPart::Text {
                text: "Describe this image.".into(),
            },
        ],
    )];
    let enc = b.encode(&m, &[3]).unwrap();
    assert_eq!(
        &enc.input_ids[..17],
        &[
            151644, 8948, 198, 2610, 525, 264, 10950, 17847, 13, 151645, 198, 151644, 872, 198,
            151652, 151655, 151655
        ]
    );
}

#[test]
fn image_count_mismatch_is_an_error() {
    let b = real_builder();
    let m = [Message {
        role: "user".into(),
        content: Content::Parts(vec![ContentPart::Image]),
    }];
    assert!(b.encode(&m, &[]).is_err());
    assert!(b.encode(&m, &[4, 4]).is_err());
}

#[test]
fn template_sources_follow_transformers_precedence() {
    let dir = std::env::temp_dir().join(format!("gta1-tmpl-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(
        dir.join("tokenizer_config.json"),
        r#"{"chat_template": "from tokenizer_config"}"#,
    )
    .unwrap();
    assert_eq!(find_chat_template(&dir).unwrap(), "from tokenizer_config");
    std::fs::write(
        dir.join("chat_template.json"),
        r#"{"chat_template": "from json"}"#,
    )
    .unwrap();
    assert_eq!(find_chat_template(&dir).unwrap(), "from json");
    std::fs::write(dir.join("chat_template.jinja"), "from jinja").unwrap();
    assert_eq!(find_chat_template(&dir).unwrap(), "from jinja");
    std::fs::remove_dir_all(&dir).unwrap();
    // The three files of the real tokenizer hold the same template.
    let real = test_data().join("qwen2.5-vl-tokenizer");
    let jinja = find_chat_template(&real).unwrap();
    let v = read_json(&real.join("tokenizer_config.json"));
    assert_eq!(v["chat_template"].as_str().unwrap(), jinja);
}
