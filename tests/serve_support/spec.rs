//! Checks answers against `api/openapi.yaml`: the status must be documented for the
//! operation, and a JSON body must validate against the documented schema (JSON Schema
//! 2020-12, which OpenAPI 3.1 uses), `$ref`s resolved inside the spec itself.
use serde_json::{json, Value};
use std::cell::RefCell;
use std::collections::BTreeSet;

pub struct Spec {
    document: Value,
    /// Operations an answer was checked for, as `METHOD path`.
    checked: RefCell<BTreeSet<String>>,
}

impl Spec {
    pub fn load() -> Self {
        let text = std::fs::read_to_string(super::repo().join("api/openapi.yaml")).unwrap();
        let document: Value = serde_yaml::from_str(&text).expect("api/openapi.yaml is valid YAML");
        assert_eq!(document["openapi"], "3.1.0");
        Self {
            document,
            checked: RefCell::new(BTreeSet::new()),
        }
    }

    pub fn yaml_text() -> String {
        std::fs::read_to_string(super::repo().join("api/openapi.yaml")).unwrap()
    }

    /// The documented response of an operation for a status, `$ref` resolved.
    fn response(&self, method: &str, template: &str, status: u16) -> &Value {
        let operation = &self.document["paths"][template][method.to_lowercase()];
        assert!(
            operation.is_object(),
            "the spec has no operation {method} {template}"
        );
        self.checked
            .borrow_mut()
            .insert(format!("{} {template}", method.to_uppercase()));
        let mut response = &operation["responses"][status.to_string()];
        assert!(
            !response.is_null(),
            "{method} {template}: status {status} is not documented in api/openapi.yaml"
        );
        if let Some(reference) = response["$ref"].as_str() {
            response = self.pointer(reference);
        }
        response
    }

    fn pointer(&self, reference: &str) -> &Value {
        let pointer = reference.strip_prefix('#').expect("local references only");
        self.document
            .pointer(pointer)
            .unwrap_or_else(|| panic!("dangling $ref {reference}"))
    }

    /// A documented status whose content type is `content_type`.
    pub fn check_status(
        &self,
        method: &str,
        template: &str,
        status: u16,
        content_type: Option<&str>,
    ) {
        let response = self.response(method, template, status);
        match content_type {
            Some(media) => assert!(
                response["content"][media].is_object(),
                "{method} {template} {status}: {media} is not the documented content"
            ),
            None => assert!(
                response["content"].is_null(),
                "{method} {template} {status}: expected no body"
            ),
        }
    }

    /// A JSON answer: documented status, and a body valid against its schema.
    pub fn check_json(&self, method: &str, template: &str, status: u16, body: &Value) {
        let response = self.response(method, template, status);
        let schema = &response["content"]["application/json"]["schema"];
        assert!(
            schema.is_object(),
            "{method} {template} {status}: no JSON schema documented"
        );
        // The whole spec is the root, so `#/components/...` references resolve.
        let mut root = self.document.clone();
        root["$schema"] = json!("https://json-schema.org/draft/2020-12/schema");
        root["allOf"] = json!([schema]);
        let validator = jsonschema::options()
            .with_draft(jsonschema::Draft::Draft202012)
            .should_validate_formats(true)
            .build(&root)
            .expect("the documented schema compiles");
        let errors: Vec<String> = validator
            .iter_errors(body)
            .map(|e| format!("{} at {}", e, e.instance_path))
            .collect();
        assert!(
            errors.is_empty(),
            "{method} {template} {status}: answer violates api/openapi.yaml:\n{}\nbody: {body}",
            errors.join("\n")
        );
    }

    /// Every operation of the spec that no answer was checked for.
    pub fn unchecked_operations(&self) -> Vec<String> {
        let mut all = Vec::new();
        for (path, operations) in self.document["paths"].as_object().unwrap() {
            for method in operations.as_object().unwrap().keys() {
                if method != "parameters" {
                    all.push(format!("{} {path}", method.to_uppercase()));
                }
            }
        }
        let checked = self.checked.borrow();
        all.into_iter().filter(|op| !checked.contains(op)).collect()
    }
}
