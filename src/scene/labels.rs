//! Semantic labels (what geometry is) and story actions (what the creature does): both are data.

/// Id of a label in a [`LabelSet`].
pub type LabelId = u8;

/// Most labels a scene may define (ids `0..MAX_LABELS`; 255 means "no label").
pub const MAX_LABELS: usize = 255;
/// Longest label or action name, bytes of UTF-8.
pub const MAX_NAME_LEN: usize = 64;
/// Most actions a scene may carry compatibility for.
pub const MAX_ACTIONS: usize = 64;

/// The built-in labels, in id order.
pub const BUILTIN_LABELS: [&str; 7] = [
    "ground", "grass", "water", "tree", "building", "road", "rock",
];
/// Priority of the built-in labels: where geometry of several labels shares a voxel, the
/// higher priority wins (water over the lake bed, a trunk over the ground it stands in).
const BUILTIN_PRIORITY: [u8; 7] = [0, 1, 6, 4, 5, 2, 3];
/// Priority given to user-defined labels unless set.
pub const DEFAULT_USER_PRIORITY: u8 = 3;

/// The default story actions of the paper (section 4).
pub const DEFAULT_ACTIONS: [&str; 5] = ["drink", "eat", "sit", "sleep", "swim"];

/// An ordered set of named labels with a merge priority each.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LabelSet {
    names: Vec<String>,
    priority: Vec<u8>,
}

impl Default for LabelSet {
    fn default() -> Self {
        LabelSet {
            names: BUILTIN_LABELS.iter().map(|s| s.to_string()).collect(),
            priority: BUILTIN_PRIORITY.to_vec(),
        }
    }
}

impl LabelSet {
    /// A set from explicit names and priorities; errors on duplicates, empty or long names.
    pub fn from_parts(names: Vec<String>, priority: Vec<u8>) -> Result<Self, String> {
        if names.len() != priority.len() {
            return Err("label names and priorities differ in count".into());
        }
        if names.len() > MAX_LABELS {
            return Err(format!(
                "{} labels, at most {MAX_LABELS} allowed",
                names.len()
            ));
        }
        for (i, n) in names.iter().enumerate() {
            check_name(n)?;
            if names[..i].contains(n) {
                return Err(format!("label {n:?} defined twice"));
            }
        }
        Ok(LabelSet { names, priority })
    }
    /// Number of labels.
    pub fn len(&self) -> usize {
        self.names.len()
    }
    /// `true` if there are no labels.
    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }
    /// Name of a label id.
    pub fn name(&self, id: LabelId) -> Option<&str> {
        self.names.get(id as usize).map(String::as_str)
    }
    /// Merge priority of a label id (0 if unknown).
    pub fn priority(&self, id: LabelId) -> u8 {
        self.priority.get(id as usize).copied().unwrap_or(0)
    }
    /// Id of a label by name (exact, case-insensitive).
    pub fn id(&self, name: &str) -> Option<LabelId> {
        self.names
            .iter()
            .position(|n| n.eq_ignore_ascii_case(name))
            .map(|i| i as LabelId)
    }
    /// Id of a label, adding it (with [`DEFAULT_USER_PRIORITY`]) if new.
    pub fn get_or_add(&mut self, name: &str) -> Result<LabelId, String> {
        if let Some(id) = self.id(name) {
            return Ok(id);
        }
        check_name(name)?;
        if self.names.len() >= MAX_LABELS {
            return Err(format!("more than {MAX_LABELS} labels"));
        }
        self.names.push(name.to_ascii_lowercase());
        self.priority.push(DEFAULT_USER_PRIORITY);
        Ok((self.names.len() - 1) as LabelId)
    }
    /// All names in id order.
    pub fn names(&self) -> &[String] {
        &self.names
    }
    /// All priorities in id order.
    pub fn priorities(&self) -> &[u8] {
        &self.priority
    }
}

/// Checks a label or action name: 1..=64 bytes, printable ASCII without spaces or commas.
pub fn check_name(n: &str) -> Result<(), String> {
    if n.is_empty() || n.len() > MAX_NAME_LEN {
        return Err(format!("name {n:?} must be 1..={MAX_NAME_LEN} bytes"));
    }
    if !n
        .bytes()
        .all(|b| b.is_ascii_graphic() && b != b',' && b != b'=')
    {
        return Err(format!(
            "name {n:?} may hold only printable ASCII without ',' or '='"
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtin_labels_have_stable_ids() {
        let l = LabelSet::default();
        assert_eq!(l.id("ground"), Some(0));
        assert_eq!(l.id("Water"), Some(2));
        assert_eq!(l.id("rock"), Some(6));
        assert!(l.priority(2) > l.priority(0));
    }

    #[test]
    fn user_labels_are_appended_once() {
        let mut l = LabelSet::default();
        let a = l.get_or_add("bench").unwrap();
        assert_eq!(a, 7);
        assert_eq!(l.get_or_add("BENCH").unwrap(), 7);
        assert!(l.get_or_add("has space").is_err());
        assert!(LabelSet::from_parts(vec!["a".into(), "a".into()], vec![0, 0]).is_err());
    }
}
