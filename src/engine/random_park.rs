//! Park-Miller "minimal standard" generator, as LAMMPS's `RanPark`.

pub struct RanPark {
    seed: i32,
}

const IA: i32 = 16807;
const IM: i32 = 2147483647;
const AM: f64 = 1.0 / IM as f64;
const IQ: i32 = 127773;
const IR: i32 = 2836;

impl RanPark {
    pub fn new(seed: i32) -> Result<Self, String> {
        if seed <= 0 {
            return Err("Invalid seed for Park random # generator".into());
        }
        Ok(Self { seed })
    }

    pub fn uniform(&mut self) -> f64 {
        let k = self.seed / IQ;
        self.seed = IA * (self.seed - k * IQ) - IR * k;
        if self.seed < 0 {
            self.seed += IM;
        }
        AM * self.seed as f64
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn minimal_standard_sequence() {
        // Park & Miller (1988): seed 1 gives 16807 after one draw and
        // 1043618065 after 10000 draws.
        let mut r = super::RanPark::new(1).unwrap();
        assert_eq!(r.uniform(), 16807.0 / 2147483647.0);
        for _ in 1..10000 {
            r.uniform();
        }
        assert_eq!(r.seed, 1043618065);
    }
}
