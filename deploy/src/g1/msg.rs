//! Unitree's low-level G1 messages (`unitree_hg::msg::dds_`), as
//! unitree_sdk2's IDL declares them, with their CDR encoding (serde) and
//! the CRC the robot checks.
//!
//! The CRC is CRC-32/MPEG-2 (polynomial 0x04C11DB7, initial 0xFFFFFFFF,
//! no reflection, no final xor) over the message's C struct in memory as
//! 32-bit little-endian words, its last word (the CRC) excluded; the C
//! layout pads each `u8` before a 4-byte field with zeros
//! ([`LowCmd::c_layout`]: 1,004 bytes; [`LowState::c_layout`]: 2,092).

use serde::de::{self, SeqAccess, Visitor};
use serde::ser::SerializeTuple;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// Motors in the messages (the G1 uses the first 29).
pub const MOTORS: usize = 35;

/// `MotorCmd_`: one motor's command, `τ = kp (q − θ) + kd (dq − θ̇) + tau`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MotorCmd {
    /// 1 enabled, 0 off.
    pub mode: u8,
    pub q: f32,
    pub dq: f32,
    pub tau: f32,
    pub kp: f32,
    pub kd: f32,
    pub reserve: u32,
}

/// `LowCmd_` (`rt/lowcmd`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LowCmd {
    /// 0: the ankles' pitch/roll (PR) mode.
    pub mode_pr: u8,
    pub mode_machine: u8,
    #[serde(with = "motors")]
    pub motor_cmd: [MotorCmd; MOTORS],
    pub reserve: [u32; 4],
    pub crc: u32,
}

/// `IMUState_`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ImuState {
    /// w, x, y, z.
    pub quaternion: [f32; 4],
    /// Body frame, rad/s.
    pub gyroscope: [f32; 3],
    pub accelerometer: [f32; 3],
    pub rpy: [f32; 3],
    pub temperature: i16,
}

/// `MotorState_`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MotorState {
    pub mode: u8,
    pub q: f32,
    pub dq: f32,
    pub ddq: f32,
    pub tau_est: f32,
    pub temperature: [i16; 2],
    pub vol: f32,
    pub sensor: [u32; 2],
    pub motor_state: u32,
    pub reserve: [u32; 4],
}

/// `LowState_` (`rt/lowstate`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LowState {
    pub version: [u32; 2],
    pub mode_pr: u8,
    pub mode_machine: u8,
    pub tick: u32,
    pub imu_state: ImuState,
    #[serde(with = "motors")]
    pub motor_state: [MotorState; MOTORS],
    #[serde(with = "wireless")]
    pub wireless_remote: [u8; 40],
    pub reserve: [u32; 4],
    pub crc: u32,
}

/// DDS type names (what unitree_sdk2 registers).
pub const LOWCMD_TYPE: &str = "unitree_hg::msg::dds_::LowCmd_";
pub const LOWSTATE_TYPE: &str = "unitree_hg::msg::dds_::LowState_";
pub const LOWCMD_TOPIC: &str = "rt/lowcmd";
pub const LOWSTATE_TOPIC: &str = "rt/lowstate";

impl Default for LowCmd {
    fn default() -> Self {
        LowCmd {
            mode_pr: 0,
            mode_machine: 0,
            motor_cmd: [MotorCmd::default(); MOTORS],
            reserve: [0; 4],
            crc: 0,
        }
    }
}

impl Default for LowState {
    fn default() -> Self {
        LowState {
            version: [0; 2],
            mode_pr: 0,
            mode_machine: 0,
            tick: 0,
            imu_state: ImuState::default(),
            motor_state: [MotorState::default(); MOTORS],
            wireless_remote: [0; 40],
            reserve: [0; 4],
            crc: 0,
        }
    }
}

/// The C struct's bytes, built field by field.
#[derive(Default)]
struct CLayout(Vec<u8>);

impl CLayout {
    fn u8_padded(&mut self, v: u8, pad: usize) {
        self.0.push(v);
        self.0.extend(std::iter::repeat_n(0, pad));
    }
    fn word(&mut self, v: [u8; 4]) {
        self.0.extend_from_slice(&v);
    }
    fn f32s(&mut self, v: &[f32]) {
        v.iter().for_each(|x| self.word(x.to_le_bytes()));
    }
    fn u32s(&mut self, v: &[u32]) {
        v.iter().for_each(|x| self.word(x.to_le_bytes()));
    }
}

impl LowCmd {
    /// The C struct's 1,004 bytes (padding zero).
    pub fn c_layout(&self) -> Vec<u8> {
        let mut c = CLayout::default();
        c.0.push(self.mode_pr);
        c.u8_padded(self.mode_machine, 2);
        for m in &self.motor_cmd {
            c.u8_padded(m.mode, 3);
            c.f32s(&[m.q, m.dq, m.tau, m.kp, m.kd]);
            c.u32s(&[m.reserve]);
        }
        c.u32s(&self.reserve);
        c.u32s(&[self.crc]);
        c.0
    }
}

impl Sealed for LowCmd {
    fn layout(&self) -> Vec<u8> {
        self.c_layout()
    }
    fn crc_mut(&mut self) -> &mut u32 {
        &mut self.crc
    }
}

impl LowState {
    /// The C struct's 2,092 bytes (padding zero).
    pub fn c_layout(&self) -> Vec<u8> {
        let mut c = CLayout::default();
        c.u32s(&self.version);
        c.0.push(self.mode_pr);
        c.u8_padded(self.mode_machine, 2);
        c.u32s(&[self.tick]);
        let i = &self.imu_state;
        c.f32s(&i.quaternion);
        c.f32s(&i.gyroscope);
        c.f32s(&i.accelerometer);
        c.f32s(&i.rpy);
        c.0.extend_from_slice(&i.temperature.to_le_bytes());
        c.0.extend_from_slice(&[0, 0]);
        for m in &self.motor_state {
            c.u8_padded(m.mode, 3);
            c.f32s(&[m.q, m.dq, m.ddq, m.tau_est]);
            c.0.extend_from_slice(&m.temperature[0].to_le_bytes());
            c.0.extend_from_slice(&m.temperature[1].to_le_bytes());
            c.f32s(&[m.vol]);
            c.u32s(&m.sensor);
            c.u32s(&[m.motor_state]);
            c.u32s(&m.reserve);
        }
        c.0.extend_from_slice(&self.wireless_remote);
        c.u32s(&self.reserve);
        c.u32s(&[self.crc]);
        c.0
    }
}

impl Sealed for LowState {
    fn layout(&self) -> Vec<u8> {
        self.c_layout()
    }
    fn crc_mut(&mut self) -> &mut u32 {
        &mut self.crc
    }
}

/// A message the robot checks with a CRC over its C layout.
pub trait Sealed {
    /// The C struct's bytes.
    fn layout(&self) -> Vec<u8>;
    fn crc_mut(&mut self) -> &mut u32;
    /// The CRC of the message (its `crc` field excluded).
    fn compute_crc(&self) -> u32 {
        crc_of(&self.layout())
    }
    /// Sets `crc`.
    fn seal(&mut self) {
        let c = self.compute_crc();
        *self.crc_mut() = c;
    }
}

/// CRC-32/MPEG-2 over the little-endian words of `c` but the last (each
/// word fed most significant byte first).
fn crc_of(c: &[u8]) -> u32 {
    const CRC: crc::Crc<u32> = crc::Crc::<u32>::new(&crc::CRC_32_MPEG_2);
    let mut d = CRC.digest();
    for w in c[..c.len() - 4].chunks_exact(4) {
        d.update(&[w[3], w[2], w[1], w[0]]);
    }
    d.finalize()
}

/// serde for fixed arrays longer than 32 (CDR: the elements, no length).
macro_rules! fixed_array {
    ($name:ident, $n:expr) => {
        mod $name {
            use super::*;
            pub fn serialize<S: Serializer, T: Serialize>(
                v: &[T; $n],
                s: S,
            ) -> Result<S::Ok, S::Error> {
                let mut t = s.serialize_tuple($n)?;
                for x in v {
                    t.serialize_element(x)?;
                }
                t.end()
            }
            pub fn deserialize<'de, D: Deserializer<'de>, T: Deserialize<'de> + Copy + Default>(
                d: D,
            ) -> Result<[T; $n], D::Error> {
                struct V<T>(std::marker::PhantomData<T>);
                impl<'de, T: Deserialize<'de> + Copy + Default> Visitor<'de> for V<T> {
                    type Value = [T; $n];
                    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                        write!(f, "{} elements", $n)
                    }
                    fn visit_seq<A: SeqAccess<'de>>(
                        self,
                        mut a: A,
                    ) -> Result<Self::Value, A::Error> {
                        let mut out = [T::default(); $n];
                        for (i, o) in out.iter_mut().enumerate() {
                            *o = a
                                .next_element()?
                                .ok_or_else(|| de::Error::invalid_length(i, &self))?;
                        }
                        Ok(out)
                    }
                }
                d.deserialize_tuple($n, V(std::marker::PhantomData))
            }
        }
    };
}
fixed_array!(motors, MOTORS);
fixed_array!(wireless, 40);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layouts_have_the_c_sizes() {
        assert_eq!(LowCmd::default().c_layout().len(), 1004);
        assert_eq!(LowState::default().c_layout().len(), 2092);
    }

    /// Unitree's word-wise CRC, written out bit by bit as its SDK
    /// documents it, agrees with the table-driven crate on our layout.
    #[test]
    fn the_crc_is_unitrees_word_wise_crc32() {
        let mut cmd = LowCmd::default();
        for (k, m) in cmd.motor_cmd.iter_mut().enumerate() {
            *m = MotorCmd {
                mode: 1,
                q: k as f32 * 0.1,
                dq: 0.0,
                tau: 0.0,
                kp: 40.0,
                kd: 2.5,
                reserve: 0,
            };
        }
        let bytes = cmd.c_layout();
        let words: Vec<u32> = bytes
            .chunks_exact(4)
            .map(|w| u32::from_le_bytes([w[0], w[1], w[2], w[3]]))
            .collect();
        let mut crc = 0xFFFF_FFFFu32;
        for &data in &words[..words.len() - 1] {
            for bit in (0..32).rev() {
                let top = crc & 0x8000_0000 != 0;
                crc <<= 1;
                if top {
                    crc ^= 0x04C1_1DB7;
                }
                if data >> bit & 1 == 1 {
                    crc ^= 0x04C1_1DB7;
                }
            }
        }
        assert_eq!(cmd.compute_crc(), crc);
        cmd.seal();
        assert_eq!(cmd.crc, crc);
        // Any changed field changes it.
        let mut other = cmd.clone();
        other.motor_cmd[3].kp = 41.0;
        assert_ne!(other.compute_crc(), cmd.crc);
    }
}
