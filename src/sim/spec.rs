//! Scene files: what `scenes/*.json` hold, parsed with the path of every bad field.
//!
//! A spec is plain data; [`crate::sim::World::load`] inserts it. Field defaults and meanings are
//! documented in docs/scenes.md ("Scene files").

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::SimError;

/// A whole scene: table, robot and objects, with the randomisation `reset(seed)` draws from.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneSpec {
    /// A short name for reports.
    pub name: String,
    /// What the scene is for.
    #[serde(default)]
    pub description: String,
    /// The table the objects stand on.
    #[serde(default)]
    pub table: TableSpec,
    /// The arm.
    #[serde(default)]
    pub robot: RobotSpec,
    /// The objects, in file order (their ids are their indices).
    pub objects: Vec<ObjectSpec>,
}

/// The table: a box whose top face is the plane z = 0.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TableSpec {
    /// The top face's extent along x, metres.
    pub x_range: [f64; 2],
    /// The top face's extent along y, metres.
    pub y_range: [f64; 2],
    /// Its thickness, metres.
    pub thickness: f64,
}

impl Default for TableSpec {
    fn default() -> Self {
        TableSpec { x_range: [-0.3, 0.95], y_range: [-0.6, 0.6], thickness: 0.05 }
    }
}

/// The arm: a URDF (the built-in UR5e-like arm by default) and its home configuration.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RobotSpec {
    /// A URDF file, relative to the scene file; `None` is the built-in arm.
    pub urdf: Option<PathBuf>,
    /// The six arm joint angles at reset, radians.
    pub home: [f64; 6],
}

impl Default for RobotSpec {
    fn default() -> Self {
        RobotSpec { urdf: None, home: super::robot::HOME }
    }
}

/// What an object is; it sets the shape, the parts and the default name.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ObjectKind {
    /// A cube (or any box): pickable, stackable.
    Block,
    /// A round bowl that things go into.
    Bowl,
    /// A flat round plate that things go onto.
    Plate,
    /// An open-topped tote that things go into.
    Bin,
    /// A long thin bar.
    Stick,
    /// A flat square stuck to the table.
    Sticker,
    /// A flat strip stuck to the table.
    Line,
    /// The turbo airplane toy: fuselage, wings and tail.
    AirplaneToy,
    /// The bus toy: a body on four wheels.
    BusToy,
    /// A cabinet fixed to the table with one drawer on a prismatic joint and a `drawer handle`.
    Drawer,
    /// A catapult: a revolute arm held by a latch that the `catapult button` releases.
    Catapult,
    /// A cabinet fixed to the table with a door on a vertical hinge and a `cupboard handle`.
    Cupboard,
}

impl ObjectKind {
    /// The kind's word in names ("block", "turbo airplane toy").
    pub fn noun(self) -> &'static str {
        match self {
            ObjectKind::Block => "block",
            ObjectKind::Bowl => "bowl",
            ObjectKind::Plate => "plate",
            ObjectKind::Bin => "bin",
            ObjectKind::Stick => "stick",
            ObjectKind::Sticker => "sticker",
            ObjectKind::Line => "line",
            ObjectKind::AirplaneToy => "turbo airplane toy",
            ObjectKind::BusToy => "bus toy",
            ObjectKind::Drawer => "drawer",
            ObjectKind::Catapult => "catapult",
            ObjectKind::Cupboard => "cupboard",
        }
    }

    /// Whether the default name starts with the colour ("red block", but "bowl").
    fn colour_in_name(self) -> bool {
        matches!(self, ObjectKind::Block | ObjectKind::Bin | ObjectKind::Sticker | ObjectKind::Line)
    }

    /// Whether the gripper can pick it up (the one table of affordances: the brain's plan
    /// validation and the scripted brain both ask here).
    pub fn pickable(self) -> bool {
        matches!(self, ObjectKind::Block | ObjectKind::Stick | ObjectKind::AirplaneToy | ObjectKind::BusToy)
    }

    /// Whether it slides when pushed.
    pub fn pushable(self) -> bool {
        self.pickable() || matches!(self, ObjectKind::Bowl | ObjectKind::Plate | ObjectKind::Bin)
    }

    /// Whether things go into it.
    pub fn container(self) -> bool {
        matches!(self, ObjectKind::Bowl | ObjectKind::Bin | ObjectKind::Drawer)
    }

    /// Whether the object is fixed to the table (it never moves).
    pub fn is_fixed(self) -> bool {
        matches!(
            self,
            ObjectKind::Sticker | ObjectKind::Line | ObjectKind::Drawer | ObjectKind::Catapult | ObjectKind::Cupboard
        )
    }

    /// Whether other objects rest *inside* it rather than on its top.
    pub fn is_container(self) -> bool {
        matches!(self, ObjectKind::Bowl | ObjectKind::Bin | ObjectKind::Drawer)
    }

    /// The default outer size, metres (x, y, z in the object's frame).
    pub fn default_size(self) -> [f64; 3] {
        match self {
            ObjectKind::Block => [0.04, 0.04, 0.04],
            ObjectKind::Bowl => [0.16, 0.16, 0.06],
            ObjectKind::Plate => [0.18, 0.18, 0.015],
            ObjectKind::Bin => [0.22, 0.16, 0.08],
            ObjectKind::Stick => [0.20, 0.025, 0.025],
            ObjectKind::Sticker => [0.06, 0.06, 0.002],
            ObjectKind::Line => [0.30, 0.015, 0.002],
            ObjectKind::AirplaneToy => [0.12, 0.12, 0.045],
            ObjectKind::BusToy => [0.14, 0.06, 0.06],
            ObjectKind::Drawer => [0.22, 0.26, 0.16],
            ObjectKind::Catapult => [0.24, 0.10, 0.06],
            ObjectKind::Cupboard => [0.20, 0.24, 0.20],
        }
    }

    /// The default mass, kg (ignored for fixed kinds, whose moving parts have their own).
    pub fn default_mass(self) -> f64 {
        match self {
            ObjectKind::Block => 0.1,
            ObjectKind::Bowl | ObjectKind::Plate => 0.3,
            ObjectKind::Bin => 0.5,
            ObjectKind::Stick => 0.08,
            ObjectKind::AirplaneToy => 0.1,
            ObjectKind::BusToy => 0.2,
            _ => 1.0,
        }
    }
}

/// The named colours objects come in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[allow(missing_docs)]
pub enum Color {
    Red,
    Green,
    Blue,
    Yellow,
    Orange,
    Purple,
    White,
    Gray,
    Black,
    Brown,
}

impl Color {
    /// The colour's word in names.
    pub fn word(self) -> &'static str {
        match self {
            Color::Red => "red",
            Color::Green => "green",
            Color::Blue => "blue",
            Color::Yellow => "yellow",
            Color::Orange => "orange",
            Color::Purple => "purple",
            Color::White => "white",
            Color::Gray => "gray",
            Color::Black => "black",
            Color::Brown => "brown",
        }
    }

    /// The colour as linear RGB in 0..1, what the renderer shades.
    pub fn rgb(self) -> [f32; 3] {
        match self {
            Color::Red => [0.85, 0.12, 0.10],
            Color::Green => [0.15, 0.70, 0.20],
            Color::Blue => [0.12, 0.25, 0.85],
            Color::Yellow => [0.95, 0.85, 0.15],
            Color::Orange => [0.95, 0.50, 0.10],
            Color::Purple => [0.55, 0.20, 0.70],
            Color::White => [0.92, 0.92, 0.90],
            Color::Gray => [0.50, 0.50, 0.52],
            Color::Black => [0.10, 0.10, 0.10],
            Color::Brown => [0.55, 0.35, 0.18],
        }
    }
}

/// One object of the scene.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectSpec {
    /// What it is.
    pub kind: ObjectKind,
    /// Its name in the scene graph; default "<colour> <kind>" for blocks, bins, stickers and
    /// lines, "<kind>" otherwise. Several objects may share a name: the graph numbers them.
    #[serde(default)]
    pub name: Option<String>,
    /// Its colour.
    pub color: Color,
    /// Outer size in metres (x, y, z in the object's own frame); the kind's default if absent.
    #[serde(default)]
    pub size: Option<[f64; 3]>,
    /// Mass in kg; the kind's default if absent.
    #[serde(default)]
    pub mass: Option<f64>,
    /// `[x, y]` (resting on the table, or on `on`) or `[x, y, z]` (the centre of its box).
    pub position: Vec<f64>,
    /// Rotation about z, degrees.
    #[serde(default)]
    pub yaw_deg: f64,
    /// The name of an object this one rests on or in (a block in the bowl, on a block, in the drawer).
    #[serde(default)]
    pub on: Option<String>,
    /// What `reset(seed)` may change.
    #[serde(default)]
    pub randomize: Option<RandomizeSpec>,
    /// The state of a drawer or a catapult at reset.
    #[serde(default)]
    pub state: Option<ArticulationState>,
}

impl ObjectSpec {
    /// The name it carries in the scene graph.
    pub fn display_name(&self) -> String {
        match &self.name {
            Some(n) => n.clone(),
            None if self.kind.colour_in_name() => format!("{} {}", self.color.word(), self.kind.noun()),
            None => self.kind.noun().to_string(),
        }
    }

    /// The size it has (given or the kind's default).
    pub fn size(&self) -> [f64; 3] {
        self.size.unwrap_or_else(|| self.kind.default_size())
    }

    /// The mass it has (given or the kind's default).
    pub fn mass(&self) -> f64 {
        self.mass.unwrap_or_else(|| self.kind.default_mass())
    }
}

/// Uniform offsets around the nominal pose that `reset(seed)` draws.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RandomizeSpec {
    /// Half-widths of the offset along x and y, metres.
    pub xy: [f64; 2],
    /// Half-width of the yaw offset, degrees.
    pub yaw_deg: f64,
}

/// The articulation state of a drawer or a catapult.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ArticulationState {
    /// Drawer: how far it is pulled out; cupboard: how far its door is swung; 0 (closed) to 1
    /// (fully open).
    pub opening: f64,
    /// Catapult: whether the arm has been released.
    pub triggered: bool,
}

/// The built-in default scene's file (scenes/default.json).
pub const DEFAULT_SCENE_JSON: &str = include_str!("../../scenes/default.json");

impl SceneSpec {
    /// The built-in default scene.
    pub fn builtin_default() -> Result<SceneSpec, SimError> {
        SceneSpec::from_json(DEFAULT_SCENE_JSON).map_err(|e| e.in_file(Path::new("built-in scenes/default.json")))
    }

    /// The scene at `path`, or the built-in default.
    pub fn from_file_or_default(path: Option<&Path>) -> Result<SceneSpec, SimError> {
        path.map_or_else(SceneSpec::builtin_default, SceneSpec::from_file)
    }

    /// Reads and checks a scene file; every error names the file and the field.
    pub fn from_file(path: &Path) -> Result<SceneSpec, SimError> {
        let text = std::fs::read_to_string(path).map_err(|e| SimError::Io { path: path.to_path_buf(), source: e })?;
        let mut spec = SceneSpec::from_json(&text).map_err(|e| e.in_file(path))?;
        if let Some(urdf) = &spec.robot.urdf
            && urdf.is_relative()
        {
            let base = path.parent().unwrap_or(Path::new("."));
            spec.robot.urdf = Some(base.join(urdf));
        }
        Ok(spec)
    }

    /// Parses and checks a scene from JSON text.
    pub fn from_json(text: &str) -> Result<SceneSpec, SimError> {
        let de = &mut serde_json::Deserializer::from_str(text);
        let spec: SceneSpec = serde_path_to_error::deserialize(de).map_err(|e| {
            let field = e.path().to_string();
            SimError::Field { file: None, field, message: e.into_inner().to_string() }
        })?;
        spec.validate()?;
        Ok(spec)
    }

    /// The checks that serde cannot make: values in range, names resolvable, objects on the table
    /// and apart. The placement checks use the nominal poses; `reset` re-checks drawn ones.
    pub fn validate(&self) -> Result<(), SimError> {
        let err = |field: String, message: String| SimError::Field { file: None, field, message };
        let t = &self.table;
        if t.x_range[0] >= t.x_range[1] || t.y_range[0] >= t.y_range[1] || t.thickness <= 0.0 {
            return Err(err("table".into(), "ranges must be increasing and thickness positive".into()));
        }
        if self.objects.is_empty() {
            return Err(err("objects".into(), "a scene needs at least one object".into()));
        }
        for (i, o) in self.objects.iter().enumerate() {
            let f = |name: &str| format!("objects[{i}].{name}");
            if o.position.len() != 2 && o.position.len() != 3 {
                return Err(err(
                    f("position"),
                    format!("expected [x, y] or [x, y, z], got {} numbers", o.position.len()),
                ));
            }
            if o.position.iter().any(|v| !v.is_finite()) {
                return Err(err(f("position"), "numbers must be finite".into()));
            }
            if o.size().iter().any(|&s| !(s > 0.0 && s < 1.0)) {
                return Err(err(f("size"), format!("each side must be in (0, 1) m, got {:?}", o.size())));
            }
            if o.mass().is_nan() || o.mass() <= 0.0 {
                return Err(err(f("mass"), format!("must be positive, got {}", o.mass())));
            }
            if let Some(s) = &o.state {
                if !(0.0..=1.0).contains(&s.opening) {
                    return Err(err(f("state.opening"), format!("must be in [0, 1], got {}", s.opening)));
                }
                if s.opening > 0.0 && !matches!(o.kind, ObjectKind::Drawer | ObjectKind::Cupboard) {
                    return Err(err(
                        f("state.opening"),
                        format!("only a drawer or a cupboard opens, this is a {}", o.kind.noun()),
                    ));
                }
                if s.triggered && o.kind != ObjectKind::Catapult {
                    return Err(err(
                        f("state.triggered"),
                        format!("only a catapult triggers, this is a {}", o.kind.noun()),
                    ));
                }
            }
            if let Some(on) = &o.on {
                match self.objects.iter().position(|p| &p.display_name() == on) {
                    None => return Err(err(f("on"), format!("no object is named '{on}'"))),
                    Some(j) if j == i => return Err(err(f("on"), "an object cannot rest on itself".into())),
                    Some(j) if self.objects[j].on.is_some() && j > i => {
                        return Err(err(f("on"), format!("'{on}' must come earlier in the file than this object")));
                    }
                    Some(_) => {}
                }
                if o.position.len() == 3 {
                    return Err(err(f("position"), "give [x, y] when `on` sets the height".into()));
                }
            }
        }
        let placed = super::layout::nominal_layout(self);
        super::layout::check_layout(self, &placed)
    }
}
