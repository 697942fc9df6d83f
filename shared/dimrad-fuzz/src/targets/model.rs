//! The enhancement network's model file
//! (`dimrad_dimensioning::network::EnhancementNetwork::from_json`): the
//! shipped `config/dimrad_model.json` with numbers replaced by hostile
//! values (beyond f32, huge, tiny, zero, negative, strings, null), keys
//! removed or added, arrays cut short or lengthened, bytes damaged, or
//! noise. Each input is rejected with an error naming the file, or accepted
//! and then gives finite corrections for every finite input.

use dimrad_dimensioning::network::{EnhancementNetwork, INPUTS};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde_json::Value;

use crate::counters::{Counters, FuzzTarget};
use crate::mutate::unstructured_text;

const SHIPPED: &str = include_str!("../../../../config/dimrad_model.json");

/// Values a number of the file is replaced with.
fn hostile(rng: &mut ChaCha8Rng) -> Value {
    match rng.random_range(0..12) {
        0 => Value::from(1e39),
        1 => Value::from(-1e39),
        2 => Value::from(f64::from(f32::MAX)),
        3 => Value::from(1e-45),
        4 => Value::from(0.0),
        5 => Value::from(-1.0),
        6 => Value::from(u64::MAX),
        7 => Value::from(1e6),
        8 => Value::Null,
        9 => Value::from("1.0"),
        10 => Value::Array(Vec::new()),
        _ => Value::from(rng.random_range(-1e7f64..1e7)),
    }
}

/// The `index`-th number leaf of `value` (depth first), if there are that
/// many; `seen` counts the leaves passed.
fn nth_number<'v>(value: &'v mut Value, index: usize, seen: &mut usize) -> Option<&'v mut Value> {
    match value {
        Value::Number(_) => {
            *seen += 1;
            (*seen - 1 == index).then_some(value)
        }
        Value::Array(items) => items
            .iter_mut()
            .find_map(|item| nth_number(item, index, seen)),
        Value::Object(fields) => fields
            .values_mut()
            .find_map(|item| nth_number(item, index, seen)),
        _ => None,
    }
}

/// A random array or object of `value` (depth first), for structural damage.
fn nth_container<'v>(
    value: &'v mut Value,
    index: usize,
    seen: &mut usize,
) -> Option<&'v mut Value> {
    if !(value.is_array() || value.is_object()) {
        return None;
    }
    *seen += 1;
    if *seen - 1 == index {
        return Some(value);
    }
    match value {
        Value::Array(items) => items
            .iter_mut()
            .find_map(|item| nth_container(item, index, seen)),
        Value::Object(fields) => fields
            .values_mut()
            .find_map(|item| nth_container(item, index, seen)),
        _ => None,
    }
}

pub(crate) struct ModelTarget {
    shipped: Value,
    numbers: usize,
    containers: usize,
    text: String,
    bytes: Vec<u8>,
}

impl ModelTarget {
    pub(crate) fn new() -> Self {
        let mut shipped: Value = serde_json::from_str(SHIPPED).expect("the shipped model is JSON");
        let (mut numbers, mut containers) = (0, 0);
        let _ = nth_number(&mut shipped, usize::MAX, &mut numbers);
        let _ = nth_container(&mut shipped, usize::MAX, &mut containers);
        Self {
            shipped,
            numbers,
            containers,
            text: String::new(),
            bytes: Vec::new(),
        }
    }

    fn mutated_json(&mut self, rng: &mut ChaCha8Rng) {
        let mut model = self.shipped.clone();
        for _ in 0..rng.random_range(1..4) {
            if rng.random_range(0..4) > 0 {
                let index = rng.random_range(0..self.numbers);
                if let Some(number) = nth_number(&mut model, index, &mut 0) {
                    *number = hostile(rng);
                }
                continue;
            }
            let index = rng.random_range(0..self.containers);
            match nth_container(&mut model, index, &mut 0) {
                Some(Value::Array(items)) if !items.is_empty() => {
                    if rng.random() {
                        items.pop();
                    } else {
                        let copy = items[0].clone();
                        items.push(copy);
                    }
                }
                Some(Value::Object(fields)) => {
                    if rng.random() {
                        let key = fields.keys().next().cloned();
                        if let Some(key) = key {
                            fields.remove(&key);
                        }
                    } else {
                        fields.insert("extra".to_owned(), Value::from(1));
                    }
                }
                _ => {}
            }
        }
        self.text = model.to_string();
    }
}

impl FuzzTarget for ModelTarget {
    fn one(&mut self, rng: &mut ChaCha8Rng, input: u64, counters: &mut Counters) -> u64 {
        match unstructured_text(rng, SHIPPED, b"1e39", &mut self.bytes) {
            Some(text) => self.text = text,
            None => self.mutated_json(rng),
        }
        match EnhancementNetwork::from_json(&self.text, "fuzz.json") {
            Ok(network) => {
                for _ in 0..4 {
                    let features: [f32; INPUTS] =
                        std::array::from_fn(|_| rng.random_range(-1e3f32..1e3));
                    let correction = network.correction(&features);
                    assert!(
                        correction.depth_cm.is_finite() && correction.height_cm.is_finite(),
                        "input {input}: an accepted model gives {correction:?} for {features:?}"
                    );
                }
                counters.add("accepted", 1);
            }
            Err(error) => {
                let message = error.to_string();
                assert!(
                    message.starts_with("fuzz.json: "),
                    "input {input}: {message}"
                );
                counters.add("rejected", 1);
            }
        }
        self.text.len() as u64
    }
}
