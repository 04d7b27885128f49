//! Who is linked to whom: the formations of a hierarchy (thesis 2.5, Algorithm 3, Test 6)
//! and explicit link graphs (section 6.1, Figure 6.2).
//!
//! A *formation* is a leader and its members at one level. Every follower is a member of
//! exactly one formation: its leader link points at the formation's leader, it is linked to
//! the other members with the level's vehicle link, and every other robot is *unlinked*: it
//! feels only the repulsive part of the level-1 vehicle link from them (the team's closest
//! spacing; or nothing, with `links.unlinked = "none"`), so a group leader keeps clear of
//! its own and other groups' members at their spacing, not at the level-2 distance (a
//! repulsion as long as level 2's d0 made group leaders flee their groups). A formation's
//! leader may itself be a member of a formation one level up, so any depth (clusters of groups, Figure 2.18) comes from the same mechanism; the
//! top leader (index 0) follows the path or the operator.
//!
//! From a bitmap: the green followers are members of the top leader's level-1 formation;
//! each further colour is a group whose first pixel in row-major order is its leader, and the
//! group leaders are members of the top leader's level-2 formation (Test 6). `[[groups]]`
//! entries move robots into further formations. With `links.pairs` the formations still give
//! every robot its leader and level, but exactly the listed pairs are linked.

use crate::potential::LinkParams;
use crate::scenario::{Scenario, Unlinked};

/// The links of one level (Table 4.6).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Level {
    /// Member to the formation's leader.
    pub leader: LinkParams,
    /// Member to member.
    pub vehicle: LinkParams,
}

/// The link structure of a team of `n` robots (index 0 = the top leader).
#[derive(Debug, Clone, PartialEq)]
pub struct Topology {
    /// Per robot: the formation it is a member of, as a number the pair pass compares four
    /// lanes at a time (exact in f64); unique per robot under `links.pairs`. The top leader
    /// has −1.
    pub class: Vec<f64>,
    /// Per robot: its group for `min_intergroup_distance_m` (the lowest-level formation it
    /// leads or else the one it belongs to), as f64.
    pub group: Vec<f64>,
    /// Per robot: the index of its formation's leader (0 for the top leader itself).
    pub parent: Vec<usize>,
    /// Per robot: its level's index into [`Self::levels`] (0 for the top leader).
    pub level: Vec<usize>,
    /// The links of levels 1, 2, … (ξ already scaled).
    pub levels: Vec<Level>,
    /// What unlinked pairs feel.
    pub unlinked: Unlinked,
    /// `links.pairs` as sorted adjacency lists (CSR): robot i's linked robots are
    /// `adjacent[offsets[i]..offsets[i + 1]]`; empty without explicit pairs.
    offsets: Vec<usize>,
    adjacent: Vec<usize>,
    /// Each formation's members (CSR by class), in index order.
    member_offsets: Vec<usize>,
    members: Vec<usize>,
    /// Whether there is more than one group.
    grouped: bool,
    /// Whether the team is one level-1 formation led by robot 0 without explicit pairs.
    flat: bool,
}

/// Index of [`Topology::class`] in [`Topology::lanes`].
pub const LANE_CLASS: usize = 0;
/// Index of [`Topology::group`] in [`Topology::lanes`].
pub const LANE_GROUP: usize = 1;

/// A topology error: the dotted key and what is wrong with it.
pub type TopologyError = (String, String);

impl Topology {
    /// Every follower a member of one formation led by robot 0, at level 1.
    pub fn flat(n: usize, leader: LinkParams, vehicle: LinkParams) -> Self {
        let mut class = vec![0.0; n];
        if n > 0 {
            class[0] = -1.0;
        }
        Self {
            group: vec![0.0; n],
            class,
            parent: vec![0; n],
            level: vec![0; n],
            levels: vec![Level { leader, vehicle }],
            unlinked: Unlinked::Repulsive,
            offsets: Vec::new(),
            adjacent: Vec::new(),
            member_offsets: vec![0, n.saturating_sub(1)],
            members: (1..n).collect(),
            grouped: false,
            flat: true,
        }
    }

    /// The topology of `scenario` for robots whose map colours are `colours` (index 0 the
    /// leader; `Some(g)` for the group colour g), with every ξ multiplied by `scale`.
    pub fn new(scenario: &Scenario, colours: &[Option<u8>], scale: f64) -> Result<Self, TopologyError> {
        let n = colours.len();
        let links = &scenario.links;
        let mut levels = vec![Level { leader: links.leader.params(scale), vehicle: links.vehicle.params(scale) }];
        levels.extend(
            links.levels.iter().map(|l| Level { leader: l.leader.params(scale), vehicle: l.vehicle.params(scale) }),
        );
        // Formations as (leader, level index); robot i's membership.
        let mut formations: Vec<(usize, usize)> = vec![(0, 0)];
        let mut member: Vec<Option<usize>> = vec![Some(0); n];
        if n > 0 {
            member[0] = None;
        }
        let find = |formations: &mut Vec<(usize, usize)>, f: (usize, usize)| {
            formations.iter().position(|&g| g == f).unwrap_or_else(|| {
                formations.push(f);
                formations.len() - 1
            })
        };
        // Colour groups: the first pixel of a colour leads the rest; the leaders join level 2.
        let mut colour_leader: [Option<usize>; 256] = [None; 256];
        for (i, c) in colours.iter().enumerate().skip(1) {
            if let Some(g) = c {
                match colour_leader[usize::from(*g)] {
                    None => colour_leader[usize::from(*g)] = Some(i),
                    Some(l) => member[i] = Some(find(&mut formations, (l, 0))),
                }
            }
        }
        if colour_leader.iter().any(Option::is_some) {
            if levels.len() < 2 {
                return Err((
                    "links.levels".into(),
                    "the map has group colours (a hierarchy, Test 6): add a [[links.levels]] table for level 2".into(),
                ));
            }
            let top = find(&mut formations, (0, 1));
            for l in colour_leader.iter().flatten() {
                member[*l] = Some(top);
            }
        }
        let mut listed: Vec<Option<usize>> = vec![None; n];
        for (k, g) in scenario.groups.iter().enumerate() {
            let key = |what: &str| format!("groups[{k}].{what}");
            if g.leader >= n {
                return Err((key("leader"), format!("robot {} is beyond the team's {n} robots", g.leader)));
            }
            let f = find(&mut formations, (g.leader, g.level - 1));
            for &m in &g.members {
                if m >= n {
                    return Err((key("members"), format!("robot {m} is beyond the team's {n} robots")));
                }
                if m == 0 {
                    return Err((key("members"), "robot 0 is the top leader and follows no one".into()));
                }
                if m == g.leader {
                    return Err((key("members"), format!("robot {m} is the group's own leader")));
                }
                if let Some(other) = listed[m].replace(k) {
                    return Err((key("members"), format!("robot {m} is also a member of groups[{other}]")));
                }
                member[m] = Some(f);
            }
        }
        let parent: Vec<usize> = member.iter().map(|m| m.map_or(0, |f| formations[f].0)).collect();
        let level: Vec<usize> = member.iter().map(|m| m.map_or(0, |f| formations[f].1)).collect();
        // Every chain of leaders must end at the top leader.
        for start in 1..n {
            let (mut i, mut hops) = (start, 0);
            while i != 0 {
                i = parent[i];
                hops += 1;
                if hops > n {
                    return Err(("groups".into(), format!("robot {start}'s chain of leaders is a cycle")));
                }
            }
        }
        // A robot's group: the lowest-level formation it leads, else its own.
        let mut group: Vec<f64> = member.iter().map(|m| m.map_or(-1.0, |f| f as f64)).collect();
        let mut lowest: Vec<usize> = vec![usize::MAX; n];
        for (f, &(l, lv)) in formations.iter().enumerate() {
            if lv < lowest[l] && (1..n).any(|i| member[i] == Some(f)) {
                lowest[l] = lv;
                group[l] = f as f64;
            }
        }
        let mut groups = group.iter().filter(|&&g| g >= 0.0);
        let first = groups.next().copied();
        let grouped = first.is_some_and(|f| groups.any(|&g| g != f));
        let mut topology = Self {
            class: member.iter().map(|m| m.map_or(-1.0, |f| f as f64)).collect(),
            group,
            parent,
            level,
            levels,
            unlinked: links.unlinked,
            offsets: Vec::new(),
            adjacent: Vec::new(),
            member_offsets: Vec::new(),
            members: Vec::new(),
            grouped,
            flat: false,
        };
        let mut lists: Vec<Vec<usize>> = vec![Vec::new(); formations.len()];
        for (i, m) in member.iter().enumerate() {
            if let Some(f) = m {
                lists[*f].push(i);
            }
        }
        topology.member_offsets.push(0);
        for l in &lists {
            topology.members.extend_from_slice(l);
            topology.member_offsets.push(topology.members.len());
        }
        topology.flat = topology.class.iter().skip(1).all(|&c| c == 0.0);
        if !links.pairs.is_empty() {
            topology.set_pairs(&links.pairs).map_err(|(k, m)| (format!("links.pairs[{k}]"), m))?;
        }
        Ok(topology)
    }

    /// Links exactly `pairs` (robot indices): every robot gets its own class, so that the
    /// pair pass treats all pairs as unlinked and adds the listed links back.
    fn set_pairs(&mut self, pairs: &[[usize; 2]]) -> Result<(), (usize, String)> {
        let n = self.class.len();
        let mut lists: Vec<Vec<usize>> = vec![Vec::new(); n];
        for (k, &[a, b]) in pairs.iter().enumerate() {
            if a >= n || b >= n {
                return Err((k, format!("robot {} is beyond the team's {n} robots", a.max(b))));
            }
            lists[a].push(b);
            lists[b].push(a);
        }
        self.offsets = Vec::with_capacity(n + 1);
        self.offsets.push(0);
        for l in &mut lists {
            l.sort_unstable();
            l.dedup();
            self.adjacent.extend_from_slice(l);
            self.offsets.push(self.adjacent.len());
        }
        for (i, c) in self.class.iter_mut().enumerate() {
            *c = i as f64 - 1.0;
        }
        self.flat = false;
        Ok(())
    }

    /// Whether every follower is a member of one level-1 formation led by robot 0 with no
    /// explicit pairs: the pair pass's plain case.
    pub fn is_flat(&self) -> bool {
        self.flat
    }

    /// The per-robot columns the pair pass reads four at a time, in the order of
    /// [`LANE_CLASS`], [`LANE_GROUP`].
    pub fn lanes(&self) -> [&[f64]; 2] {
        [&self.class, &self.group]
    }

    /// Whether `links.pairs` lists the links.
    pub fn has_pairs(&self) -> bool {
        !self.offsets.is_empty()
    }

    /// Whether the team has more than one group (`min_intergroup_distance_m` is defined).
    pub fn is_grouped(&self) -> bool {
        self.grouped
    }

    /// The robots `links.pairs` links to `i` (empty without explicit pairs).
    pub fn listed(&self, i: usize) -> &[usize] {
        if self.offsets.is_empty() { &[] } else { &self.adjacent[self.offsets[i]..self.offsets[i + 1]] }
    }

    /// Whether robots i and j are linked.
    pub fn linked(&self, i: usize, j: usize) -> bool {
        if self.has_pairs() { self.listed(i).binary_search(&j).is_ok() } else { self.class[i] == self.class[j] }
    }

    /// Robot i's links: its level's leader and vehicle links.
    pub fn links_of(&self, i: usize) -> &Level {
        &self.levels[self.level[i]]
    }

    /// The level-1 vehicle link's cutoff: the reach of every pair force a level-1 robot
    /// feels, and of the unlinked pairs' repulsion; the neighbour grid's cell size. Robots of
    /// higher levels and explicit pairs reach their links through [`Self::linked_set`].
    pub fn vehicle_reach(&self) -> f64 {
        self.levels[0].vehicle.cutoff()
    }

    /// Whether robot i's links may reach beyond [`Self::vehicle_reach`], so that a pass over
    /// the neighbour grid must visit [`Self::linked_set`] itself.
    pub fn links_reach_far(&self, i: usize) -> bool {
        self.has_pairs() || self.level[i] != 0
    }

    /// The robots linked to robot i (its fellow members, or its listed pairs), in index
    /// order; robot i itself may be among them.
    pub fn linked_set(&self, i: usize) -> &[usize] {
        if self.has_pairs() {
            self.listed(i)
        } else {
            let c = self.class[i];
            if c < 0.0 {
                &[]
            } else {
                &self.members[self.member_offsets[c as usize]..self.member_offsets[c as usize + 1]]
            }
        }
    }
}

/// The force that an unlinked robot feels from a pair force of weight `w` (attracting when
/// positive): its repulsive part, or nothing.
#[inline]
pub fn unlinked_weight(unlinked: Unlinked, w: f64) -> f64 {
    match unlinked {
        Unlinked::Repulsive => w.min(0.0),
        Unlinked::None => 0.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scenario(extra: &str) -> Scenario {
        let text = format!("[world]\nmap = \"m.png\"\n[[links.levels]]\nvehicle = {{ d0 = 12.0 }}\n{extra}");
        Scenario::from_toml(&text, "t.toml", std::path::Path::new("/"), &[]).expect("valid")
    }

    #[test]
    fn colour_groups_make_a_two_level_hierarchy() {
        // Leader, two greens, blue ×3, yellow ×2 (Test 6's structure).
        let colours = [None, None, None, Some(0), Some(0), Some(0), Some(1), Some(1)];
        let t = Topology::new(&scenario(""), &colours, 1.0).expect("valid");
        assert_eq!(t.parent, vec![0, 0, 0, 0, 3, 3, 0, 6]);
        assert_eq!(t.level, vec![0, 0, 0, 1, 0, 0, 1, 0]);
        // Greens linked together, not with the blue members; the two group leaders linked.
        assert!(t.linked(1, 2) && t.linked(4, 5) && t.linked(3, 6));
        assert!(!t.linked(1, 4) && !t.linked(4, 7) && !t.linked(3, 4));
        // Groups: the leader's is the greens', a group leader's is its own group's.
        assert_eq!(t.group[0], t.group[1]);
        assert_eq!(t.group[3], t.group[4]);
        assert_ne!(t.group[3], t.group[6]);
        assert!(t.is_grouped() && !t.is_flat());
    }

    #[test]
    fn explicit_groups_give_any_depth_and_cycles_are_refused() {
        // 1 leads 2 and 3 (level 1); 1 is a level-2 member under the top leader.
        let s =
            scenario("[[groups]]\nleader = 1\nmembers = [2, 3]\n[[groups]]\nleader = 0\nmembers = [1]\nlevel = 2\n");
        let t = Topology::new(&s, &[None; 4], 1.0).expect("valid");
        assert_eq!(t.parent, vec![0, 0, 1, 1]);
        assert_eq!(t.level, vec![0, 1, 0, 0]);
        let s = scenario("[[groups]]\nleader = 2\nmembers = [1]\n[[groups]]\nleader = 1\nmembers = [2]\n");
        let (key, message) = Topology::new(&s, &[None; 3], 1.0).expect_err("a cycle");
        assert_eq!(key, "groups");
        assert!(message.contains("cycle"), "{message}");
        let s = scenario("[[groups]]\nleader = 1\nmembers = [2, 7]\n");
        assert_eq!(Topology::new(&s, &[None; 3], 1.0).expect_err("out of range").0, "groups[0].members");
    }

    #[test]
    fn explicit_pairs_link_exactly_the_listed_robots() {
        let s = scenario("[links]\npairs = [[0, 1], [1, 2], [2, 3]]\n");
        let t = Topology::new(&s, &[None; 4], 1.0).expect("valid");
        assert!(t.linked(1, 2) && t.linked(2, 1) && t.linked(3, 2) && t.linked(1, 0));
        assert!(!t.linked(1, 3) && !t.linked(2, 0) && !t.linked(3, 0));
        assert_eq!(t.listed(2), &[1, 3]);
        let s = scenario("[links]\npairs = [[0, 9]]\n");
        assert_eq!(Topology::new(&s, &[None; 4], 1.0).expect_err("beyond").0, "links.pairs[0]");
    }

    #[test]
    fn group_colours_without_a_second_level_are_an_error() {
        let s =
            Scenario::from_toml("[world]\nmap = \"m.png\"\n", "t.toml", std::path::Path::new("/"), &[]).expect("ok");
        assert_eq!(Topology::new(&s, &[None, Some(2), Some(2)], 1.0).expect_err("no level 2").0, "links.levels");
        assert!(Topology::new(&s, &[None, None, None], 1.0).expect("flat").is_flat());
    }
}
