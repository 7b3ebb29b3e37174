//! The XCP parts of the A2L: the A2ML that declares the IF_DATA grammar, the module's
//! IF_DATA XCP (protocol layer, DAQ with its event, page switching, UDP transport), the
//! calibration segment's pages and each measurement's event.
//!
//! The A2ML declares only what we write, in the shape of the XCP standard's IF_DATA so a
//! calibration tool that knows XCP reads the same words (it is written here from the format,
//! not copied from ASAM's AML file). Every figure is taken from the slave that answers:
//! command list, packet sizes, DAQ bounds, timestamp, event, page properties.

use std::fmt::Write as _;
use std::net::SocketAddr;

use firmware::xcp_pages::{REFERENCE_PAGE_PROPERTIES, WORKING_PAGE_PROPERTIES};
use host_sim::xcp_ecu::EVENTS;
use xcp::codes::OPTIONAL_COMMANDS;
use xcp::daq::{
    EVENT_MAX_DAQ_LIST, EVENT_TIME_UNIT_1MS, MAX_DAQ, MAX_ENTRY_SIZE, TIMESTAMP_LEN,
    TIMESTAMP_UNIT_1US,
};
use xcp::slave::{
    MAX_CHECKSUM_BLOCK, MAX_CTO, MAX_DTO, PROTOCOL_LAYER_VERSION, TRANSPORT_LAYER_VERSION,
};

/// Where the A2L says the ECU listens unless told otherwise: 127.0.0.1:5555 (as in the
/// README's `host-sim serve --xcp 127.0.0.1:5555`).
pub fn default_address() -> SocketAddr {
    SocketAddr::from(([127, 0, 0, 1], 5555))
}

/// The A2ML block (inside MODULE, before any IF_DATA).
pub fn a2ml() -> String {
    let commands: Vec<String> = OPTIONAL_COMMANDS
        .iter()
        .map(|(code, name)| format!("\"{name}\" = {code}"))
        .collect();
    let mut a = String::new();
    let w = &mut a;
    let _ = writeln!(w, "    /begin A2ML");
    let _ = write!(
        w,
        r#"      struct ProtocolLayer {{
        uint;  /* protocol layer version */
        uint; uint; uint; uint; uint; uint; uint;  /* timeouts T1..T7 (ms) */
        uchar;  /* MAX_CTO */
        uint;   /* MAX_DTO */
        enum {{ "BYTE_ORDER_MSB_LAST" = 0, "BYTE_ORDER_MSB_FIRST" = 1 }};
        enum {{ "ADDRESS_GRANULARITY_BYTE" = 1, "ADDRESS_GRANULARITY_WORD" = 2, "ADDRESS_GRANULARITY_DWORD" = 4 }};
        taggedstruct {{
          ("OPTIONAL_CMD" enum {{ {} }})*;
        }};
      }};
      struct DaqEvent {{
        char[101];  /* name */
        char[9];    /* short name */
        uint;       /* channel number */
        enum {{ "DAQ" = 1, "STIM" = 2, "DAQ_STIM" = 3 }};
        uchar;  /* most DAQ lists on it (0xFF: any) */
        uchar;  /* cycle */
        uchar;  /* cycle unit (6: 1 ms) */
        uchar;  /* priority */
      }};
      struct Daq {{
        enum {{ "STATIC" = 0, "DYNAMIC" = 1 }};
        uint;   /* MAX_DAQ */
        uint;   /* event channels */
        uchar;  /* predefined lists */
        enum {{ "OPTIMISATION_TYPE_DEFAULT" = 0 }};
        enum {{ "ADDRESS_EXTENSION_FREE" = 0, "ADDRESS_EXTENSION_ODT" = 1, "ADDRESS_EXTENSION_DAQ" = 3 }};
        enum {{ "IDENTIFICATION_FIELD_TYPE_ABSOLUTE" = 0, "IDENTIFICATION_FIELD_TYPE_RELATIVE_BYTE" = 1, "IDENTIFICATION_FIELD_TYPE_RELATIVE_WORD" = 2, "IDENTIFICATION_FIELD_TYPE_RELATIVE_WORD_ALIGNED" = 3 }};
        enum {{ "GRANULARITY_ODT_ENTRY_SIZE_DAQ_BYTE" = 1, "GRANULARITY_ODT_ENTRY_SIZE_DAQ_WORD" = 2, "GRANULARITY_ODT_ENTRY_SIZE_DAQ_DWORD" = 4, "GRANULARITY_ODT_ENTRY_SIZE_DAQ_DLONG" = 8 }};
        uchar;  /* largest ODT entry */
        enum {{ "NO_OVERLOAD_INDICATION" = 0, "OVERLOAD_INDICATION_PID" = 1, "OVERLOAD_INDICATION_EVENT" = 2 }};
        taggedstruct {{
          "PRESCALER_SUPPORTED";
          block "TIMESTAMP_SUPPORTED" struct {{
            uint;  /* ticks per unit */
            enum {{ "NO_TIMESTAMP" = 0, "SIZE_BYTE" = 1, "SIZE_WORD" = 2, "SIZE_DWORD" = 4 }};
            enum {{ "UNIT_1NS" = 0, "UNIT_10NS" = 1, "UNIT_100NS" = 2, "UNIT_1US" = 3, "UNIT_10US" = 4, "UNIT_100US" = 5, "UNIT_1MS" = 6, "UNIT_10MS" = 7, "UNIT_100MS" = 8, "UNIT_1S" = 9 }};
          }};
          (block "EVENT" struct DaqEvent)*;
        }};
      }};
      struct Pag {{
        uchar;  /* segments */
        taggedstruct {{ "FREEZE_SUPPORTED"; }};
      }};
      struct Page {{
        uchar;  /* page number */
        enum {{ "ECU_ACCESS_NOT_ALLOWED" = 0, "ECU_ACCESS_WITHOUT_XCP_ONLY" = 1, "ECU_ACCESS_WITH_XCP_ONLY" = 2, "ECU_ACCESS_DONT_CARE" = 3 }};
        enum {{ "XCP_READ_ACCESS_NOT_ALLOWED" = 0, "XCP_READ_ACCESS_WITHOUT_ECU_ONLY" = 1, "XCP_READ_ACCESS_WITH_ECU_ONLY" = 2, "XCP_READ_ACCESS_DONT_CARE" = 3 }};
        enum {{ "XCP_WRITE_ACCESS_NOT_ALLOWED" = 0, "XCP_WRITE_ACCESS_WITHOUT_ECU_ONLY" = 1, "XCP_WRITE_ACCESS_WITH_ECU_ONLY" = 2, "XCP_WRITE_ACCESS_DONT_CARE" = 3 }};
        taggedstruct {{ "INIT_SEGMENT" uchar; }};
      }};
      struct Segment {{
        uchar;  /* segment number */
        uchar;  /* pages */
        uchar;  /* address extension */
        uchar;  /* compression */
        uchar;  /* encryption */
        taggedstruct {{
          block "CHECKSUM" struct {{
            enum {{ "XCP_ADD_11" = 1, "XCP_ADD_12" = 2, "XCP_ADD_14" = 3, "XCP_ADD_22" = 4, "XCP_ADD_24" = 5, "XCP_ADD_44" = 6, "XCP_CRC_16" = 7, "XCP_CRC_16_CITT" = 8, "XCP_CRC_32" = 9, "XCP_USER_DEFINED" = 255 }};
            taggedstruct {{ "MAX_BLOCK_SIZE" ulong; }};
          }};
          (block "PAGE" struct Page)*;
        }};
      }};
      taggedunion DaqEventRef {{
        "FIXED_EVENT_LIST" taggedstruct {{ ("EVENT" uint)*; }};
      }};
      taggedstruct CommonParameters {{
        block "PROTOCOL_LAYER" struct ProtocolLayer;
        block "SEGMENT" struct Segment;
        block "DAQ" struct Daq;
        block "PAG" struct Pag;
        block "DAQ_EVENT" taggedunion DaqEventRef;
      }};
      struct UdpIp {{
        uint;  /* transport layer version */
        uint;  /* port */
        taggedunion {{ "HOST_NAME" char[256]; "ADDRESS" char[15]; }};
      }};
      block "IF_DATA" taggedunion IfData {{
        "XCP" struct {{
          taggedstruct CommonParameters;
          taggedstruct {{
            block "XCP_ON_UDP_IP" struct {{
              struct UdpIp;
              taggedstruct CommonParameters;
            }};
          }};
        }};
      }};
"#,
        commands.join(", ")
    );
    let _ = writeln!(w, "    /end A2ML");
    a
}

/// The module's IF_DATA XCP: how to reach the ECU and what its slave can do.
pub fn module_if_data(address: SocketAddr) -> String {
    let mut a = String::new();
    let w = &mut a;
    let _ = writeln!(w, "    /begin IF_DATA XCP");
    let _ = writeln!(w, "      /begin PROTOCOL_LAYER");
    // Version as major.minor in one word; T1 (command timeout) 1 s, T4 (DAQ start) 2 s, the
    // programming timeouts unused.
    let _ = writeln!(
        w,
        "        0x{:02X}00 1000 2000 0 2000 0 0 0 {MAX_CTO} {MAX_DTO} BYTE_ORDER_MSB_LAST ADDRESS_GRANULARITY_BYTE",
        PROTOCOL_LAYER_VERSION
    );
    for (_, name) in OPTIONAL_COMMANDS {
        let _ = writeln!(w, "        OPTIONAL_CMD {name}");
    }
    let _ = writeln!(w, "      /end PROTOCOL_LAYER");
    let _ = writeln!(w, "      /begin DAQ");
    let _ = writeln!(
        w,
        "        DYNAMIC {MAX_DAQ} {} 0 OPTIMISATION_TYPE_DEFAULT ADDRESS_EXTENSION_FREE IDENTIFICATION_FIELD_TYPE_ABSOLUTE GRANULARITY_ODT_ENTRY_SIZE_DAQ_BYTE {MAX_ENTRY_SIZE} NO_OVERLOAD_INDICATION",
        EVENTS.len()
    );
    let _ = writeln!(w, "        PRESCALER_SUPPORTED");
    let _ = writeln!(
        w,
        "        /begin TIMESTAMP_SUPPORTED 1 {} {} /end TIMESTAMP_SUPPORTED",
        timestamp_size(),
        timestamp_unit()
    );
    for (k, e) in EVENTS.iter().enumerate() {
        let _ = writeln!(
            w,
            "        /begin EVENT \"{}\" \"{}\" {k} DAQ {EVENT_MAX_DAQ_LIST} {} {EVENT_TIME_UNIT_1MS} 0 /end EVENT",
            e.name,
            short_name(e.name, e.cycle_ms),
            e.cycle_ms
        );
    }
    let _ = writeln!(w, "      /end DAQ");
    let _ = writeln!(w, "      /begin PAG 1 /end PAG");
    let _ = writeln!(
        w,
        "      /begin XCP_ON_UDP_IP 0x{:02X}00 {} ADDRESS \"{}\" /end XCP_ON_UDP_IP",
        TRANSPORT_LAYER_VERSION,
        address.port(),
        address.ip()
    );
    let _ = writeln!(w, "    /end IF_DATA");
    a
}

/// The calibration segment's IF_DATA: segment 0, its reference and working page.
pub fn segment_if_data() -> String {
    let mut a = String::new();
    let w = &mut a;
    let _ = writeln!(w, "        /begin IF_DATA XCP");
    let _ = writeln!(w, "          /begin SEGMENT 0 2 0 0 0");
    let _ = writeln!(
        w,
        "            /begin CHECKSUM XCP_CRC_32 MAX_BLOCK_SIZE 0x{MAX_CHECKSUM_BLOCK:X} /end CHECKSUM"
    );
    for (page, props) in [(0, REFERENCE_PAGE_PROPERTIES), (1, WORKING_PAGE_PROPERTIES)] {
        let _ = writeln!(
            w,
            "            /begin PAGE {page} {} /end PAGE",
            page_access(props)
        );
    }
    let _ = writeln!(w, "          /end SEGMENT");
    let _ = writeln!(w, "        /end IF_DATA");
    a
}

/// A measurement's IF_DATA: the controller task's event.
pub fn measurement_if_data() -> String {
    "      /begin IF_DATA XCP /begin DAQ_EVENT FIXED_EVENT_LIST EVENT 0 /end DAQ_EVENT /end IF_DATA\n"
        .to_string()
}

/// GET_PAGE_INFO's property bits as the A2L's three access words: ECU access (bits 0–1),
/// XCP read (bits 2–3), XCP write (bits 4–5); each pair "without the other" / "with it".
fn page_access(props: u8) -> String {
    let word = |bits: u8, what: &str, other: &str| match bits & 3 {
        0 => format!("{what}_NOT_ALLOWED"),
        1 => format!("{what}_WITHOUT_{other}_ONLY"),
        2 => format!("{what}_WITH_{other}_ONLY"),
        _ => format!("{what}_DONT_CARE"),
    };
    format!(
        "{} {} {}",
        word(props, "ECU_ACCESS", "XCP"),
        word(props >> 2, "XCP_READ_ACCESS", "ECU"),
        word(props >> 4, "XCP_WRITE_ACCESS", "ECU")
    )
}

/// The A2L's word for the timestamp's size (bytes).
fn timestamp_size() -> &'static str {
    match TIMESTAMP_LEN {
        0 => "NO_TIMESTAMP",
        1 => "SIZE_BYTE",
        2 => "SIZE_WORD",
        _ => "SIZE_DWORD",
    }
}

/// The A2L's word for the timestamp's unit code (GET_DAQ_RESOLUTION_INFO's, 0 = 1 ns … 9 = 1 s).
fn timestamp_unit() -> &'static str {
    const UNITS: [&str; 10] = [
        "UNIT_1NS",
        "UNIT_10NS",
        "UNIT_100NS",
        "UNIT_1US",
        "UNIT_10US",
        "UNIT_100US",
        "UNIT_1MS",
        "UNIT_10MS",
        "UNIT_100MS",
        "UNIT_1S",
    ];
    UNITS
        .get(usize::from(TIMESTAMP_UNIT_1US))
        .copied()
        .unwrap_or("UNIT_1US")
}

/// An event's short name (at most 8 characters): its words' initials and its cycle.
fn short_name(name: &str, cycle_ms: u8) -> String {
    let initials: String = name
        .split_whitespace()
        .filter_map(|w| w.chars().next())
        .map(|c| c.to_ascii_uppercase())
        .collect();
    format!("{initials}{cycle_ms}ms").chars().take(8).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn page_words_follow_the_property_bits() {
        assert_eq!(
            page_access(REFERENCE_PAGE_PROPERTIES),
            "ECU_ACCESS_DONT_CARE XCP_READ_ACCESS_DONT_CARE XCP_WRITE_ACCESS_NOT_ALLOWED"
        );
        assert_eq!(
            page_access(WORKING_PAGE_PROPERTIES),
            "ECU_ACCESS_DONT_CARE XCP_READ_ACCESS_DONT_CARE XCP_WRITE_ACCESS_DONT_CARE"
        );
        assert_eq!(
            page_access(0b01_10_01),
            "ECU_ACCESS_WITHOUT_XCP_ONLY XCP_READ_ACCESS_WITH_ECU_ONLY XCP_WRITE_ACCESS_WITHOUT_ECU_ONLY"
        );
    }
}
