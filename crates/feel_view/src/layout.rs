//! The viewer's layouts: which panels show what, for a recording, a live
//! session and a replay results folder. Decided from the inputs as plain
//! data (so a test reads it) and sent to Rerun as its blueprint, with the
//! data, so a file opens laid out and a spawned viewer shows the same.

use rerun::blueprint as bp;

/// What a panel draws.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Panel {
    /// The hand and object in 3-D.
    Space3D,
    /// Images and 2-D drawings (the maps).
    Space2D,
    /// Series over the timeline.
    Plot,
    /// Text events.
    Log,
    /// A bar chart (the posterior now, interestingness per location).
    Bars,
    /// A text document.
    Text,
}

/// One panel: its kind, title and the entities it shows.
#[derive(Debug, Clone, PartialEq)]
pub struct View {
    /// What it draws.
    pub panel: Panel,
    /// Its title.
    pub name: String,
    /// The entity its space starts at (3-D and 2-D panels), else `/`.
    pub origin: String,
    /// The entities shown: paths, `…/**` for a subtree.
    pub contents: Vec<String>,
}

impl View {
    /// A panel showing `contents`.
    pub fn new(panel: Panel, name: impl Into<String>, contents: Vec<String>) -> View {
        View { panel, name: name.into(), origin: "/".into(), contents }
    }

    /// A 3-D or 2-D panel of everything under `origin`.
    pub fn space(panel: Panel, name: impl Into<String>, origin: &str) -> View {
        View { panel, name: name.into(), origin: origin.into(), contents: vec!["$origin/**".into()] }
    }
}

/// How panels are arranged.
#[derive(Debug, Clone, PartialEq)]
pub enum Layout {
    /// One tab per child.
    Tabs(String, Vec<Layout>),
    /// Side by side, with each child's share of the width.
    Row(String, Vec<Layout>, Vec<f32>),
    /// One above the other, with each child's share of the height.
    Column(String, Vec<Layout>, Vec<f32>),
    /// A panel.
    View(View),
}

impl Layout {
    /// The container's or panel's title.
    pub fn name(&self) -> &str {
        match self {
            Layout::Tabs(name, _) | Layout::Row(name, _, _) | Layout::Column(name, _, _) => name,
            Layout::View(view) => &view.name,
        }
    }

    /// Every panel, depth first.
    pub fn views(&self) -> Vec<&View> {
        match self {
            Layout::View(view) => vec![view],
            Layout::Tabs(_, children) | Layout::Row(_, children, _) | Layout::Column(_, children, _) => {
                children.iter().flat_map(Layout::views).collect()
            }
        }
    }

    /// The panel titled `name`, if any.
    pub fn view(&self, name: &str) -> Option<&View> {
        self.views().into_iter().find(|v| v.name == name)
    }

    fn to_rerun(&self) -> bp::ContainerLike {
        let children = |c: &[Layout]| c.iter().map(Layout::to_rerun).collect::<Vec<_>>();
        match self {
            Layout::Tabs(name, c) => bp::Tabs::new(children(c)).with_name(name).into(),
            Layout::Row(name, c, shares) => {
                let row = bp::Horizontal::new(children(c)).with_name(name);
                if shares.len() == c.len() {
                    row.with_column_shares(shares.clone()).into()
                } else {
                    row.into()
                }
            }
            Layout::Column(name, c, shares) => {
                let column = bp::Vertical::new(children(c)).with_name(name);
                if shares.len() == c.len() {
                    column.with_row_shares(shares.clone()).into()
                } else {
                    column.into()
                }
            }
            Layout::View(v) => {
                let origin = v.origin.as_str();
                let contents = v.contents.clone();
                match v.panel {
                    Panel::Space3D => {
                        bp::Spatial3DView::new(&v.name).with_origin(origin).with_contents(contents).into()
                    }
                    Panel::Space2D => {
                        bp::Spatial2DView::new(&v.name).with_origin(origin).with_contents(contents).into()
                    }
                    Panel::Plot => {
                        bp::TimeSeriesView::new(&v.name).with_origin(origin).with_contents(contents).into()
                    }
                    Panel::Log => {
                        bp::TextLogView::new(&v.name).with_origin(origin).with_contents(contents).into()
                    }
                    Panel::Bars => {
                        bp::BarChartView::new(&v.name).with_origin(origin).with_contents(contents).into()
                    }
                    Panel::Text => {
                        bp::TextDocumentView::new(&v.name).with_origin(origin).with_contents(contents).into()
                    }
                }
            }
        }
    }
}

/// The whole view's layout: the one item's, or a tab per item.
pub fn root(items: Vec<Layout>) -> Option<Layout> {
    match items.len() {
        0 => None,
        1 => items.into_iter().next(),
        _ => Some(Layout::Tabs("feel".into(), items)),
    }
}

/// Rerun's blueprint for `layout`, its time panel on `timeline`.
pub fn blueprint(layout: &Layout, timeline: &str) -> bp::Blueprint {
    bp::Blueprint::new(layout.to_rerun())
        .with_auto_layout(false)
        .with_auto_views(false)
        .with_time_panel(bp::TimePanel::new().with_timeline(timeline))
}

/// What a session's layout is made of: its entity and which of its series
/// have data.
#[derive(Debug, Clone, Default)]
pub struct SessionParts {
    /// The tab's title.
    pub title: String,
    /// The session's entity (`/sessions/<name>`).
    pub base: String,
    /// Joints plotted as the fingers' inner links (the BH8's), or every
    /// joint of another hand.
    pub inner: Vec<String>,
    /// The spread joint, if the hand has one.
    pub spread: Option<String>,
    /// The other joints (the BH8's outer links).
    pub others: Vec<String>,
    /// Whether any strain (effort) was recorded.
    pub strain: bool,
    /// Whether the wrist yaw was recorded.
    pub yaw: bool,
    /// A live session's classes (empty for a recording).
    pub classes: Vec<String>,
}

/// A recording's or live session's layout: the hand and object in 3-D and
/// the events beside the joint series, each kind on its own axis; a live
/// session adds the posterior per class over time and the posterior now.
pub fn session(p: &SessionParts) -> Layout {
    let base = &p.base;
    let joints = |names: &[String]| names.iter().map(|n| format!("{base}/joints/{n}")).collect::<Vec<_>>();
    let live = !p.classes.is_empty();
    let mut left =
        vec![Layout::View(View::space(Panel::Space3D, "hand and object", &format!("{base}/world")))];
    if live {
        left.push(Layout::View(View::new(
            Panel::Plot,
            "posterior per class",
            p.classes.iter().map(|c| format!("{base}/decision/posterior/{c}")).collect(),
        )));
    }
    left.push(Layout::View(View::new(
        Panel::Log,
        if live { "events: contacts, steps and choices" } else { "events: contacts" },
        vec![format!("{base}/events")],
    )));
    let left_shares = if live { vec![0.5, 0.3, 0.2] } else { vec![0.7, 0.3] };
    let mut right = Vec::new();
    let finger_title = if p.spread.is_some() { "inner links (rad)" } else { "joints" };
    if !p.inner.is_empty() {
        right.push(Layout::View(View::new(Panel::Plot, finger_title, joints(&p.inner))));
    }
    if let Some(spread) = &p.spread {
        right.push(Layout::View(View::new(
            Panel::Plot,
            "spread (rad)",
            joints(std::slice::from_ref(spread)),
        )));
    }
    if !p.others.is_empty() {
        right.push(Layout::View(View::new(Panel::Plot, "outer links (rad)", joints(&p.others))));
    }
    if p.strain {
        right.push(Layout::View(View::new(Panel::Plot, "strain", vec![format!("{base}/strain/**")])));
    }
    if p.yaw {
        right.push(Layout::View(View::new(Panel::Plot, "wrist yaw (°)", vec![format!("{base}/wrist/**")])));
    }
    if live {
        right.push(Layout::View(View::new(
            Panel::Bars,
            "posterior now (classes in the model's order)",
            vec![format!("{base}/decision/posterior")],
        )));
    }
    Layout::Row(
        p.title.clone(),
        vec![
            Layout::Column("space and events".into(), left, left_shares),
            Layout::Column("series".into(), right, vec![]),
        ],
        vec![0.55, 0.45],
    )
}

/// One episode of a replay, as drawn.
#[derive(Debug, Clone)]
pub struct EpisodePart {
    /// Its entity (`/replay/<policy>/b<β>/episode-<r>`).
    pub base: String,
    /// Its title: repetition, true object, decision.
    pub title: String,
    /// Whether its interestingness per location was kept.
    pub interest: bool,
}

/// A replay results folder's layout: a tab per policy and threshold, in it
/// each drawn episode's posterior per class over the steps beside its
/// interestingness per location at the step chosen, and the mean
/// interestingness and visit maps as images.
/// `maps` are the map entities logged (a policy without interestingness
/// has none of its own).
pub fn results(title: &str, tabs: &[(String, String, Vec<EpisodePart>)], maps: &[String]) -> Layout {
    let tabs = tabs
        .iter()
        .map(|(name, map_base, episodes)| {
            let mut rows: Vec<Layout> = episodes
                .iter()
                .map(|e| {
                    let mut row = vec![Layout::View(View::new(
                        Panel::Plot,
                        format!("{}: posterior per class", e.title),
                        vec![format!("{}/posterior", e.base)],
                    ))];
                    if e.interest {
                        row.push(Layout::View(View::new(
                            Panel::Bars,
                            format!("{}: interestingness per location", e.title),
                            vec![format!("{}/interestingness", e.base)],
                        )));
                    }
                    Layout::Row(e.title.clone(), row, vec![])
                })
                .collect();
            let images: Vec<Layout> = [
                (
                    "interestingness",
                    "mean interestingness (rows: classes, columns: locations; white 0, darkest the most)",
                ),
                (
                    "visits",
                    "contacts per location (rows: classes, columns: locations; white 0, darkest the most)",
                ),
            ]
            .into_iter()
            .map(|(kind, title)| (format!("{map_base}/{kind}"), title))
            .filter(|(origin, _)| maps.contains(origin))
            .map(|(origin, title)| Layout::View(View::space(Panel::Space2D, title, &origin)))
            .collect();
            if !images.is_empty() {
                rows.push(Layout::Row("maps".into(), images, vec![]));
            }
            Layout::Column(name.clone(), rows, vec![])
        })
        .collect();
    Layout::Tabs(title.into(), tabs)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parts(classes: &[&str]) -> SessionParts {
        SessionParts {
            title: "box1-07".into(),
            base: "/sessions/box1-07".into(),
            inner: vec!["f1".into(), "f2".into(), "f3".into()],
            spread: Some("spread".into()),
            others: vec!["f1_outer".into()],
            strain: true,
            yaw: true,
            classes: classes.iter().map(|c| (*c).to_string()).collect(),
        }
    }

    #[test]
    fn a_recording_has_each_kind_of_series_on_its_own_axis() {
        let layout = session(&parts(&[]));
        let names: Vec<&str> = layout.views().iter().map(|v| v.name.as_str()).collect();
        assert_eq!(
            names,
            [
                "hand and object",
                "events: contacts",
                "inner links (rad)",
                "spread (rad)",
                "outer links (rad)",
                "strain",
                "wrist yaw (°)"
            ]
        );
        let inner = layout.view("inner links (rad)").expect("inner links");
        assert_eq!(
            inner.contents,
            ["/sessions/box1-07/joints/f1", "/sessions/box1-07/joints/f2", "/sessions/box1-07/joints/f3"]
        );
        assert_eq!(
            layout.view("strain").map(|v| v.contents.clone()),
            Some(vec!["/sessions/box1-07/strain/**".into()])
        );
        assert_eq!(
            layout.view("hand and object").map(|v| v.origin.as_str()),
            Some("/sessions/box1-07/world")
        );
        assert!(layout.views().iter().all(|v| v.panel != Panel::Bars), "no posterior for a recording");
    }

    #[test]
    fn a_live_session_adds_the_posterior_over_time_and_now() {
        let layout = session(&parts(&["box1", "cyl1"]));
        let over_time = layout.view("posterior per class").expect("posterior over time");
        assert_eq!(over_time.panel, Panel::Plot);
        assert_eq!(
            over_time.contents,
            ["/sessions/box1-07/decision/posterior/box1", "/sessions/box1-07/decision/posterior/cyl1"]
        );
        let now = layout.view("posterior now (classes in the model's order)").expect("posterior now");
        assert_eq!(
            (now.panel, now.contents.as_slice()),
            (Panel::Bars, &["/sessions/box1-07/decision/posterior".to_string()][..])
        );
        assert!(layout.view("events: contacts, steps and choices").is_some());
    }

    #[test]
    fn a_hand_without_strain_or_spread_shows_no_empty_panels() {
        let mut p = parts(&[]);
        (p.spread, p.others, p.strain) = (None, vec![], false);
        let layout = session(&p);
        assert!(layout.view("strain").is_none() && layout.view("spread (rad)").is_none());
        assert_eq!(layout.view("joints").map(|v| v.contents.len()), Some(3));
    }

    #[test]
    fn a_replay_has_a_tab_per_policy_and_threshold_with_its_maps_as_images() {
        let episode = |r: u32| EpisodePart {
            base: format!("/replay/familiarity/b0.90/episode-{r:03}"),
            title: format!("repetition {r}"),
            interest: true,
        };
        let layout = results(
            "results",
            &[
                ("familiarity β 0.90".into(), "/maps/familiarity/b0.90".into(), vec![episode(0), episode(1)]),
                ("passive β 0.90".into(), "/maps/passive/b0.90".into(), vec![episode(0)]),
            ],
            &[
                "/maps/familiarity/b0.90/interestingness".into(),
                "/maps/familiarity/b0.90/visits".into(),
                "/maps/passive/b0.90/visits".into(),
            ],
        );
        let Layout::Tabs(_, tabs) = &layout else { panic!("tabs") };
        assert_eq!(tabs.len(), 2);
        assert_eq!(tabs[0].name(), "familiarity β 0.90");
        // Passive has no interestingness map: only its visits.
        let passive: Vec<&str> =
            tabs[1].views().iter().filter(|v| v.panel == Panel::Space2D).map(|v| v.origin.as_str()).collect();
        assert_eq!(passive, ["/maps/passive/b0.90/visits"]);
        let views = tabs[0].views();
        assert_eq!(views.iter().filter(|v| v.panel == Panel::Plot).count(), 2);
        assert_eq!(views.iter().filter(|v| v.panel == Panel::Bars).count(), 2);
        let maps: Vec<&str> =
            views.iter().filter(|v| v.panel == Panel::Space2D).map(|v| v.origin.as_str()).collect();
        assert_eq!(maps, ["/maps/familiarity/b0.90/interestingness", "/maps/familiarity/b0.90/visits"]);
        assert!(views.iter().all(|v| v.panel != Panel::Space3D), "no 3-D pile of rings");
    }

    #[test]
    fn one_item_is_its_own_root_and_several_are_tabs() {
        assert!(root(vec![]).is_none());
        let one = root(vec![session(&parts(&[]))]).expect("one");
        assert_eq!(one.name(), "box1-07");
        let two = root(vec![session(&parts(&[])), session(&parts(&[]))]).expect("two");
        assert!(matches!(two, Layout::Tabs(_, ref c) if c.len() == 2));
        // Rerun accepts it.
        let _ = blueprint(&two, "session_time");
    }
}
