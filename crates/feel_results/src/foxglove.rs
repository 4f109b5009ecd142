//! `feel layout`: a Foxglove layout for one recording (or live session), in
//! the format Foxglove exports and imports (`configById`, `layout`; a
//! panel's title in its config's `foxglovePanelTitle`). Every plotted path
//! is the recording's own topic and field index, labelled by the
//! recording's channel, joint and class names, so the layout fits imported
//! files and any hand as well as feel's own recordings.

use feel_log::Recording;
use serde_json::{Value, json};

fn series(value: String, label: &str) -> Value {
    json!({ "value": value, "label": label, "enabled": true, "timestampMethod": "receiveTime" })
}

fn plot(title: &str, paths: Vec<Value>) -> Value {
    json!({
        "foxglovePanelTitle": title,
        "paths": paths,
        "showXAxisLabels": true,
        "showYAxisLabels": true,
        "showLegend": true,
        "legendDisplay": "floating",
        "isSynced": true,
        "xAxisVal": "timestamp",
    })
}

/// The recording's joint-state series on `topic`, if it has that topic.
fn names_on<'a>(recording: &'a Recording, topic: &str) -> Option<&'a [String]> {
    if topic == recording.hand_topic {
        Some(&recording.hand.names)
    } else if topic == recording.table_topic {
        Some(&recording.table.names)
    } else {
        None
    }
}

/// The layout for `recording`: a 3-D panel (the robot description and
/// transforms, when the file has them), its channels, the strain of every
/// joint that recorded one, the wrist yaw, a live session's posterior per
/// class, and the contact markers.
pub fn layout(recording: &Recording) -> Value {
    let channels = &recording.meta.channels;
    let has = |topic: &str| recording.topics.contains_key(topic);
    let mut panels = serde_json::Map::new();
    let (tf, description) = (has(feel_log::TF_TOPIC), has(feel_log::ROBOT_DESCRIPTION_TOPIC));
    let mut topics = serde_json::Map::new();
    for (topic, shown) in [
        (feel_log::ROBOT_DESCRIPTION_TOPIC, description),
        (feel_log::TF_TOPIC, tf),
        ("/tf_static", has("/tf_static")),
    ] {
        if shown {
            topics.insert(topic.into(), json!({ "visible": true }));
        }
    }
    let mut three_d = json!({
        "foxglovePanelTitle": "Hand and object",
        "scene": { "transforms": { "labelSize": 0.02, "axisScale": 0.3 } },
        "cameraState": {
            "perspective": true, "distance": 0.9, "phi": 55, "thetaOffset": 35,
            "targetOffset": [0, 0, 0.1], "target": [0, 0, 0], "targetOrientation": [0, 0, 0, 1],
            "fovy": 45, "near": 0.01, "far": 50
        },
        "topics": topics,
        "layers": { "grid": {
            "visible": true, "frameLocked": true, "label": "Grid", "instanceId": "grid",
            "layerId": "foxglove.Grid", "frameId": "world", "size": 0.6, "divisions": 12,
            "lineWidth": 1, "color": "#b0b0b080", "position": [0, 0, 0], "rotation": [0, 0, 0]
        } },
    });
    if tf {
        three_d["followTf"] = json!("world");
        three_d["followMode"] = json!("follow-pose");
    }
    panels.insert("3D!feel-hand".into(), three_d);

    // Each channel the method reads, on its own topic and index.
    let wrist = channels.wrist();
    let mut read = Vec::new();
    let mut wrist_path = None;
    for (k, c) in channels.columns.iter().enumerate() {
        let Some(index) = names_on(recording, &c.topic).and_then(|n| n.iter().position(|j| *j == c.joint))
        else {
            continue;
        };
        let label = if c.unit.is_empty() { c.name.clone() } else { format!("{} ({})", c.name, c.unit) };
        let path = series(format!("{}.{}[{index}]", c.topic, c.value.name()), &label);
        if Some(k) == wrist { wrist_path = Some(path) } else { read.push(path) }
    }
    let mut ids = vec!["3D!feel-hand".to_string()];
    if !read.is_empty() {
        panels.insert("Plot!feel-channels".into(), plot("Channels the method reads", read));
        ids.push("Plot!feel-channels".into());
    }
    // The strain of every joint of the hand's topic that recorded one.
    let hand = &recording.hand;
    let strained: Vec<Value> = (0..hand.names.len())
        .filter(|&j| (0..hand.len()).any(|i| hand.effort(i, j).is_finite() && hand.effort(i, j) != 0.0))
        .map(|j| series(format!("{}.effort[{j}]", recording.hand_topic), &hand.names[j]))
        .collect();
    if !strained.is_empty() {
        panels.insert("Plot!feel-strain".into(), plot("Strain (effort) per joint", strained));
        ids.push("Plot!feel-strain".into());
    }
    if let Some(path) = wrist_path {
        panels.insert("Plot!feel-wrist".into(), plot("Wrist yaw", vec![path]));
        ids.push("Plot!feel-wrist".into());
    }
    if let Some(first) = recording.decisions.first() {
        let paths = first
            .classes
            .iter()
            .enumerate()
            .map(|(i, class)| series(format!("{}.posterior[{i}]", feel_log::DECISION_TOPIC), class))
            .collect();
        let mut posterior = plot("Posterior per class", paths);
        posterior["minYValue"] = json!(0);
        posterior["maxYValue"] = json!(1);
        panels.insert("Plot!feel-posterior".into(), posterior);
        ids.push("Plot!feel-posterior".into());
    }
    if has(feel_log::CONTACT_TOPIC) {
        panels.insert(
            "RawMessages!feel-contact".into(),
            json!({ "foxglovePanelTitle": "Contact markers", "topicPath": feel_log::CONTACT_TOPIC, "diffEnabled": false, "expansion": "all" }),
        );
        ids.push("RawMessages!feel-contact".into());
    }
    json!({
        "configById": panels,
        "globalVariables": {},
        "userNodes": {},
        "playbackConfig": { "speed": 1 },
        "layout": tree(&ids),
    })
}

/// [`layout`] as the JSON text written to a file, two-space indented.
pub fn layout_text(recording: &Recording) -> String {
    // A `Value` always serialises.
    serde_json::to_string_pretty(&layout(recording)).unwrap_or_default()
}

/// The 3-D panel on the left (with the contact markers under it, when
/// there are some), the plots stacked on the right.
fn tree(ids: &[String]) -> Value {
    let (three_d, rest) = ids.split_first().map_or((None, &[][..]), |(f, r)| (Some(f), r));
    let markers = rest.iter().find(|id| id.starts_with("RawMessages!"));
    let plots: Vec<&String> = rest.iter().filter(|id| !id.starts_with("RawMessages!")).collect();
    let left = match (three_d, markers) {
        (Some(d), Some(m)) => {
            json!({ "direction": "column", "splitPercentage": 70, "first": d, "second": m })
        }
        (Some(d), None) => json!(d),
        (None, _) => Value::Null,
    };
    let right = column(&plots);
    if right.is_null() {
        left
    } else {
        json!({ "direction": "row", "splitPercentage": 45, "first": left, "second": right })
    }
}

/// Panels one above the other, in equal shares.
fn column(ids: &[&String]) -> Value {
    match ids {
        [] => Value::Null,
        [one] => json!(one),
        [first, rest @ ..] => json!({
            "direction": "column",
            "splitPercentage": 100.0 / ids.len() as f64,
            "first": first,
            "second": column(rest),
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_reference_recording_gets_its_own_topics_names_and_no_posterior() {
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../recordings/box1/session-07.mcap");
        let recording = Recording::open(&path).unwrap();
        let layout = layout(&recording);
        let panels = layout["configById"].as_object().unwrap();
        assert!(panels.values().all(|c| c.get("title").is_none() && c["foxglovePanelTitle"].is_string()));
        assert!(!panels.contains_key("Plot!feel-posterior"), "no decisions, no posterior");
        let channels = &panels["Plot!feel-channels"]["paths"];
        let labels: Vec<&str> =
            channels.as_array().unwrap().iter().map(|p| p["label"].as_str().unwrap()).collect();
        assert_eq!(labels, ["f1 (rad)", "f2 (rad)", "f3 (rad)", "spread (rad)"]);
        for path in
            channels.as_array().unwrap().iter().chain(panels["Plot!feel-strain"]["paths"].as_array().unwrap())
        {
            let value = path["value"].as_str().unwrap();
            let (topic, rest) = value.split_once('.').unwrap();
            assert!(recording.topics.contains_key(topic), "{value}");
            let index: usize = rest.split_once('[').unwrap().1.trim_end_matches(']').parse().unwrap();
            assert!(index < recording.hand.names.len(), "{value}");
        }
        assert_eq!(panels["3D!feel-hand"]["followTf"], "world");
    }

    #[test]
    fn panels_stack_in_equal_shares_beside_the_3d_panel() {
        let ids: Vec<String> = ["3D!a", "Plot!b", "Plot!c", "RawMessages!d"].map(String::from).to_vec();
        let t = tree(&ids);
        assert_eq!(t["first"]["first"], "3D!a");
        assert_eq!(t["first"]["second"], "RawMessages!d");
        assert_eq!(t["second"]["first"], "Plot!b");
        assert_eq!(t["second"]["second"], "Plot!c");
        assert_eq!(t["second"]["splitPercentage"], 50.0);
    }
}
