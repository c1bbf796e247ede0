//! The MaxStream 9XStream radio in transparent mode (docs/devices.md):
//! what the CanSat sends arrives as sent. The CanSat sends either our CSV
//! line `TEAM,HH:MM:SS,PACKET,LAT,LON,ALT\r\n` or the GGA of its own GPS;
//! the test (or the simulated world) hands it reports and it sends one
//! line each. Anything the driver sends goes out over the air and is
//! only counted.

use super::nmea::{self, UtcTime};
use super::runner::SerialDevice;
use rover::devices::{BeaconReport, GpsFix};
use std::collections::VecDeque;
use std::time::Instant;

/// What the CanSat's firmware sends.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BeaconFormat {
    Csv,
    Gga,
}

#[derive(Debug)]
pub struct XStreamBeacon {
    pub team: String,
    pub format: BeaconFormat,
    queue: VecDeque<String>,
    /// Packets sent (reports and raw lines).
    pub sent: u64,
    /// Reports without a packet number get this counter's next value.
    packets: u32,
    pub bytes_from_driver: u64,
}

impl XStreamBeacon {
    pub fn new(team: &str, format: BeaconFormat) -> Self {
        Self {
            team: team.to_string(),
            format,
            queue: VecDeque::new(),
            sent: 0,
            packets: 0,
            bytes_from_driver: 0,
        }
    }

    /// Sends one report as the CanSat would.
    pub fn send_report(&mut self, report: &BeaconReport) {
        let line = self.format_report(report, &UtcTime::now());
        self.queue.push_back(line);
    }

    /// Sends a raw line (its line end included) as it is.
    pub fn send_line(&mut self, line: &str) {
        self.queue.push_back(line.to_string());
    }

    pub fn format_report(&mut self, report: &BeaconReport, time: &UtcTime) -> String {
        self.packets = report.packet.unwrap_or(self.packets + 1);
        match self.format {
            BeaconFormat::Csv => format!(
                "{},{},{},{:.6},{:.6},{:.1}\r\n",
                self.team,
                time.colon_hms(),
                self.packets,
                report.position.lat,
                report.position.lon,
                report.alt_m
            ),
            BeaconFormat::Gga => nmea::gga(
                "GP",
                time,
                Some(&GpsFix {
                    position: report.position,
                    alt_m: report.alt_m,
                    quality: 1,
                    sats: 7,
                    hdop: 1.4,
                }),
            ),
        }
    }
}

impl SerialDevice for XStreamBeacon {
    fn receive(&mut self, bytes: &[u8], _now: Instant, _out: &mut Vec<u8>) {
        self.bytes_from_driver += bytes.len() as u64;
    }

    fn tick(&mut self, _now: Instant, out: &mut Vec<u8>) {
        while let Some(line) = self.queue.pop_front() {
            out.extend_from_slice(line.as_bytes());
            self.sent += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::emulators::nmea::checksum;
    use crate::emulators::runner::Emulator;
    use crate::emulators::test_support::{scratch, Client};
    use rover::geo::LatLon;

    fn report(packet: Option<u32>) -> BeaconReport {
        BeaconReport {
            position: LatLon::new(39.790656, -119.972883),
            alt_m: 1261.44,
            packet,
        }
    }

    #[test]
    fn csv_lines_carry_team_time_packet_and_position() {
        let mut b = XStreamBeacon::new("NEVADASAT", BeaconFormat::Csv);
        let t = UtcTime::from_unix(1_180_202_671.0);
        assert_eq!(
            b.format_report(&report(Some(412)), &t),
            "NEVADASAT,18:04:31,412,39.790656,-119.972883,1261.4\r\n"
        );
        // Without its own counter, packets count up from the last one.
        assert!(b.format_report(&report(None), &t).contains(",413,"));
    }

    #[test]
    fn sends_each_report_once_as_csv_or_gga() {
        let dir = scratch("beacon");
        let emu = Emulator::spawn(
            &dir,
            "beacon",
            XStreamBeacon::new("NEVADASAT", BeaconFormat::Csv),
        )
        .expect("emulator");
        let mut c = Client::open(emu.link(), 9600);
        emu.device().send_report(&report(Some(7)));
        let line = c.read_line();
        let f: Vec<&str> = line.split(',').collect();
        assert_eq!(
            (f.len(), f[0], f[2], f[3], f[4], f[5]),
            (6, "NEVADASAT", "7", "39.790656", "-119.972883", "1261.4"),
            "{line}"
        );
        emu.device().format = BeaconFormat::Gga;
        emu.device().send_report(&report(Some(8)));
        let gga = c.read_line();
        let star = gga.rfind('*').expect("checksum");
        assert!(
            gga.starts_with("$GPGGA,") && gga.contains(",3947.43936,N,11958.37298,W,1,"),
            "{gga}"
        );
        assert_eq!(
            u8::from_str_radix(&gga[star + 1..], 16).expect("hex"),
            checksum(&gga.as_bytes()[1..star])
        );
        emu.device().send_line("garbage,\r\n");
        assert_eq!(c.read_line(), "garbage,");
        assert_eq!(emu.device().sent, 3);
        let _ = std::fs::remove_dir_all(dir);
    }
}
