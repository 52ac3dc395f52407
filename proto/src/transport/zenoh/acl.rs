//! [`AclConfig`]: who may do what on the learner, turned into zenoh's
//! `access_control` section ([`AclConfig::zenoh_json`]).
//!
//! Zenoh checks every message crossing a link of the node that holds the
//! ACL (the learner, or a router in front of it) against the authenticated
//! identity of the other side: its user name (user/password
//! authentication) or its certificate's common name (mTLS). Everything not
//! allowed below is denied (`default_permission: deny`). With prefix `p`:
//!
//! | who | may |
//! |---|---|
//! | actor `id` (user `actor-<id>`) | put on `p/traj/<id>` and `p/control/<id>`; subscribe to and query `p/policy`; receive `p/policy` puts and replies |
//! | the learner | subscribe to `p/traj/*`, `p/control/*`; put and answer `p/policy`; answer `p/status` (rules needed only where a router holds the ACL) |
//! | anyone authenticated | query `p/status` and receive its replies |
//!
//! Actors also receive the learner's subscriber and queryable declarations
//! (so their publications and queries are routed to it). An actor's put on
//! another actor's key or on `p/policy`, or its subscriber on `p/traj/*`, is
//! dropped at the learner's ingress: the learner never sees it.

use serde::{Deserialize, Serialize};
use serde_json::{Value, json};

use super::config::config_error;
use crate::transport::TransportError;

/// Which authenticated identity the ACL's names are matched against.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AclIdentity {
    /// The user name of user/password authentication (needs
    /// `users_file` on the learner).
    #[default]
    Username,
    /// The common name (CN) of the peer's client certificate (needs mTLS).
    CertCommonName,
}

/// One actor allowed to connect.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AclActor {
    /// The actor id of its keys (`traj/<id>`, `control/<id>`).
    pub id: u32,
    /// Its identity (user name or certificate CN). Default:
    /// `actor-<id>` ([`AclActor::default_name`]).
    #[serde(default)]
    pub name: Option<String>,
}

impl AclActor {
    /// The conventional identity of actor `id`: `actor-<id>`.
    pub fn default_name(id: u32) -> String {
        format!("actor-{id}")
    }

    /// The identity this actor authenticates with.
    pub fn name(&self) -> String {
        self.name
            .clone()
            .unwrap_or_else(|| Self::default_name(self.id))
    }
}

/// The learner-side access control (see the module docs for the rules).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AclConfig {
    /// What the names below are matched against. Default: username.
    pub identity: AclIdentity,
    /// The learner's identity. Default: `learner`.
    pub learner: String,
    /// The actors allowed to publish, each on its own keys only. Default:
    /// none (no actor may publish).
    pub actors: Vec<AclActor>,
}

impl Default for AclConfig {
    fn default() -> Self {
        Self {
            identity: AclIdentity::Username,
            learner: "learner".to_string(),
            actors: Vec::new(),
        }
    }
}

impl AclConfig {
    /// An ACL by user name for `learner_user` and the `(actor_id, user)`
    /// pairs.
    pub fn for_actors(learner_user: &str, actors: &[(u32, String)]) -> Self {
        Self {
            identity: AclIdentity::Username,
            learner: learner_user.to_string(),
            actors: actors
                .iter()
                .map(|(id, user)| AclActor {
                    id: *id,
                    name: Some(user.clone()),
                })
                .collect(),
        }
    }

    /// An ACL by user name for `learner_user` and actors `actor-<id>`.
    pub fn for_actor_ids(learner_user: &str, ids: impl IntoIterator<Item = u32>) -> Self {
        Self {
            identity: AclIdentity::Username,
            learner: learner_user.to_string(),
            actors: ids
                .into_iter()
                .map(|id| AclActor { id, name: None })
                .collect(),
        }
    }

    /// Names are non-empty, and no actor id or name appears twice.
    pub fn validate(&self) -> Result<(), TransportError> {
        if self.learner.trim().is_empty() {
            return Err(config_error("acl.learner is empty"));
        }
        let mut ids = std::collections::HashSet::new();
        let mut names = std::collections::HashSet::new();
        names.insert(self.learner.clone());
        for a in &self.actors {
            let name = a.name();
            if name.trim().is_empty() {
                return Err(config_error(format!(
                    "acl actor {} has an empty name",
                    a.id
                )));
            }
            if !ids.insert(a.id) {
                return Err(config_error(format!("acl actor id {} appears twice", a.id)));
            }
            if !names.insert(name.clone()) {
                return Err(config_error(format!(
                    "acl name `{name}` is used twice (actor {})",
                    a.id
                )));
            }
        }
        Ok(())
    }

    /// Zenoh's `access_control` section for keys under `prefix`.
    pub fn zenoh_json(&self, prefix: &str) -> Value {
        let p = prefix;
        let (traj, control, policy, status) = (
            format!("{p}/traj/*"),
            format!("{p}/control/*"),
            format!("{p}/policy"),
            format!("{p}/status"),
        );
        let rule = |id: &str, messages: &[&str], flow: &str, keys: &[&str]| {
            json!({
                "id": id,
                "messages": messages,
                "flows": [flow],
                "permission": "allow",
                "key_exprs": keys,
            })
        };
        let subject = |id: &str, name: &str| match self.identity {
            AclIdentity::Username => json!({ "id": id, "usernames": [name] }),
            AclIdentity::CertCommonName => json!({ "id": id, "cert_common_names": [name] }),
        };

        let mut rules = vec![
            // Anyone: the status query and its answer.
            rule("status-query-in", &["query"], "ingress", &[&status]),
            rule(
                "status-answer-out",
                &["reply", "declare_queryable"],
                "egress",
                &[&status],
            ),
            // Actors: the policy, and seeing where their data goes.
            rule(
                "actor-policy-in",
                &["declare_subscriber", "query"],
                "ingress",
                &[&policy],
            ),
            rule(
                "actor-policy-out",
                &["put", "reply", "declare_queryable"],
                "egress",
                &[&policy],
            ),
            rule(
                "actor-see-learner-out",
                &["declare_subscriber"],
                "egress",
                &[&traj, &control],
            ),
            // The learner (where a router in front of it holds the ACL).
            rule(
                "learner-subscribe-in",
                &["declare_subscriber"],
                "ingress",
                &[&traj, &control],
            ),
            rule("learner-data-out", &["put"], "egress", &[&traj, &control]),
            rule(
                "learner-serve-in",
                &["put", "declare_queryable", "reply"],
                "ingress",
                &[&policy],
            ),
            rule(
                "learner-status-in",
                &["declare_queryable", "reply"],
                "ingress",
                &[&status],
            ),
            rule(
                "learner-queries-out",
                &["query", "declare_subscriber"],
                "egress",
                &[&policy],
            ),
            rule("learner-status-out", &["query"], "egress", &[&status]),
        ];
        let mut subjects = vec![json!({ "id": "anyone" }), subject("learner", &self.learner)];
        let mut policies = vec![
            json!({
                "id": "status",
                "rules": ["status-query-in", "status-answer-out"],
                "subjects": ["anyone"],
            }),
            json!({
                "id": "learner",
                "rules": [
                    "learner-subscribe-in", "learner-data-out", "learner-serve-in",
                    "learner-status-in", "learner-queries-out", "learner-status-out",
                ],
                "subjects": ["learner"],
            }),
        ];
        let mut actor_subjects = Vec::new();
        for a in &self.actors {
            let (rule_id, subject_id) =
                (format!("actor-{}-publish", a.id), format!("actor-{}", a.id));
            rules.push(rule(
                &rule_id,
                &["put"],
                "ingress",
                &[
                    &format!("{p}/traj/{}", a.id),
                    &format!("{p}/control/{}", a.id),
                ],
            ));
            subjects.push(subject(&subject_id, &a.name()));
            policies.push(json!({
                "id": format!("actor-{}", a.id),
                "rules": [rule_id],
                "subjects": [subject_id.clone()],
            }));
            actor_subjects.push(subject_id);
        }
        if !actor_subjects.is_empty() {
            policies.push(json!({
                "id": "actors",
                "rules": ["actor-policy-in", "actor-policy-out", "actor-see-learner-out"],
                "subjects": actor_subjects,
            }));
        }
        json!({
            "enabled": true,
            "default_permission": "deny",
            "rules": rules,
            "subjects": subjects,
            "policies": policies,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn generated_acl_is_accepted_by_zenoh() {
        let acl = AclConfig::for_actor_ids("learner", [1, 2]);
        let mut c = ::zenoh::Config::default();
        c.insert_json5("access_control", &acl.zenoh_json("striker").to_string())
            .unwrap();
        let back: Value = serde_json::from_str(&c.get_json("access_control").unwrap()).unwrap();
        assert_eq!(back["default_permission"], "deny");
        assert!(
            back["rules"]
                .as_array()
                .unwrap()
                .iter()
                .any(|r| r["id"] == "actor-2-publish"
                    && r["key_exprs"] == json!(["striker/traj/2", "striker/control/2"]))
        );
    }

    #[test]
    fn duplicate_actors_are_refused() {
        let acl = AclConfig::for_actors("learner", &[(1, "a".into()), (1, "b".into())]);
        assert!(
            acl.validate()
                .unwrap_err()
                .to_string()
                .contains("appears twice")
        );
        let acl = AclConfig::for_actors("learner", &[(1, "learner".into())]);
        assert!(
            acl.validate()
                .unwrap_err()
                .to_string()
                .contains("used twice")
        );
    }
}
