//! Fixes: operations applied to atoms during a run, in definition order.

pub mod balance;
pub mod gravity;
pub mod nve_sphere;
pub mod wall_gran_region;

pub use balance::Balance;
pub use gravity::Gravity;
pub use nve_sphere::NveSphere;
pub use wall_gran_region::WallGranRegion;

#[derive(Clone, Debug)]
pub enum Fix {
    Gravity(Gravity),
    NveSphere(NveSphere),
    WallGranRegion(Box<WallGranRegion>),
    Balance(Balance),
}

impl Fix {
    pub fn id(&self) -> &str {
        match self {
            Fix::Gravity(f) => &f.id,
            Fix::NveSphere(f) => &f.id,
            Fix::WallGranRegion(f) => &f.id,
            Fix::Balance(f) => &f.id,
        }
    }

    pub fn style(&self) -> &'static str {
        match self {
            Fix::Gravity(_) => "gravity",
            Fix::NveSphere(_) => "nve/sphere",
            Fix::WallGranRegion(_) => "wall/gran/region",
            Fix::Balance(_) => "balance",
        }
    }
}
