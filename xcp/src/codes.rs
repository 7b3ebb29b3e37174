//! Numbers of the XCP protocol layer (ASAM MCD-1 XCP 1.x, part 2).

/// Packet identifiers of responses.
pub const PID_RES: u8 = 0xFF;
pub const PID_ERR: u8 = 0xFE;
pub const PID_EV: u8 = 0xFD;
pub const PID_SERV: u8 = 0xFC;

/// Standard commands.
pub const CONNECT: u8 = 0xFF;
pub const DISCONNECT: u8 = 0xFE;
pub const GET_STATUS: u8 = 0xFD;
pub const SYNCH: u8 = 0xFC;
pub const GET_COMM_MODE_INFO: u8 = 0xFB;
pub const GET_ID: u8 = 0xFA;
pub const SET_MTA: u8 = 0xF6;
pub const UPLOAD: u8 = 0xF5;
pub const SHORT_UPLOAD: u8 = 0xF4;
pub const BUILD_CHECKSUM: u8 = 0xF3;
/// Calibration commands.
pub const DOWNLOAD: u8 = 0xF0;
pub const DOWNLOAD_NEXT: u8 = 0xEF;
pub const SHORT_DOWNLOAD: u8 = 0xED;
/// Page switching.
pub const SET_CAL_PAGE: u8 = 0xEB;
pub const GET_CAL_PAGE: u8 = 0xEA;
pub const GET_PAG_PROCESSOR_INFO: u8 = 0xE9;
pub const GET_SEGMENT_INFO: u8 = 0xE8;
pub const GET_PAGE_INFO: u8 = 0xE7;
pub const COPY_CAL_PAGE: u8 = 0xE4;

/// Error codes of an ERR packet.
pub const ERR_CMD_SYNCH: u8 = 0x00;
pub const ERR_CMD_BUSY: u8 = 0x10;
pub const ERR_DAQ_ACTIVE: u8 = 0x11;
pub const ERR_PGM_ACTIVE: u8 = 0x12;
pub const ERR_CMD_UNKNOWN: u8 = 0x20;
pub const ERR_CMD_SYNTAX: u8 = 0x21;
pub const ERR_OUT_OF_RANGE: u8 = 0x22;
pub const ERR_WRITE_PROTECTED: u8 = 0x23;
pub const ERR_ACCESS_DENIED: u8 = 0x24;
pub const ERR_ACCESS_LOCKED: u8 = 0x25;
pub const ERR_PAGE_NOT_VALID: u8 = 0x26;
pub const ERR_MODE_NOT_VALID: u8 = 0x27;
pub const ERR_SEGMENT_NOT_VALID: u8 = 0x28;
pub const ERR_SEQUENCE: u8 = 0x29;
pub const ERR_DAQ_CONFIG: u8 = 0x2A;
pub const ERR_MEMORY_OVERFLOW: u8 = 0x30;
pub const ERR_GENERIC: u8 = 0x31;
pub const ERR_VERIFY: u8 = 0x32;

/// RESOURCE bits of CONNECT's response.
pub const RESOURCE_CAL_PAG: u8 = 0x01;
pub const RESOURCE_DAQ: u8 = 0x04;
pub const RESOURCE_STIM: u8 = 0x08;
pub const RESOURCE_PGM: u8 = 0x10;

/// Checksum types of BUILD_CHECKSUM.
pub const XCP_ADD_44: u8 = 0x06;
pub const XCP_CRC_32: u8 = 0x09;

/// Modes of SET_CAL_PAGE / GET_CAL_PAGE: which access the page is for.
pub const CAL_PAGE_ECU: u8 = 0x01;
pub const CAL_PAGE_XCP: u8 = 0x02;
pub const CAL_PAGE_ALL: u8 = 0x80;

/// GET_ID types.
pub const ID_ASCII: u8 = 0x00;
pub const ID_ASAM_MC2_FILENAME: u8 = 0x01;

/// Dynamic DAQ commands.
pub const SET_DAQ_PTR: u8 = 0xE2;
pub const WRITE_DAQ: u8 = 0xE1;
pub const SET_DAQ_LIST_MODE: u8 = 0xE0;
pub const START_STOP_DAQ_LIST: u8 = 0xDE;
pub const START_STOP_SYNCH: u8 = 0xDD;
pub const GET_DAQ_CLOCK: u8 = 0xDC;
pub const GET_DAQ_PROCESSOR_INFO: u8 = 0xDA;
pub const GET_DAQ_RESOLUTION_INFO: u8 = 0xD9;
pub const GET_DAQ_EVENT_INFO: u8 = 0xD7;
pub const FREE_DAQ: u8 = 0xD6;
pub const ALLOC_DAQ: u8 = 0xD5;
pub const ALLOC_ODT: u8 = 0xD4;
pub const ALLOC_ODT_ENTRY: u8 = 0xD3;

/// Event codes of EV packets.
pub const EV_SESSION_TERMINATED: u8 = 0x07;

/// The commands this slave answers beyond the four every slave must (CONNECT, DISCONNECT,
/// GET_STATUS, SYNCH), named as the A2L's OPTIONAL_CMD lists them. Every other code is
/// answered ERR_CMD_UNKNOWN (a test holds the slave to this list).
pub const OPTIONAL_COMMANDS: [(u8, &str); 27] = [
    (GET_COMM_MODE_INFO, "GET_COMM_MODE_INFO"),
    (GET_ID, "GET_ID"),
    (SET_MTA, "SET_MTA"),
    (UPLOAD, "UPLOAD"),
    (SHORT_UPLOAD, "SHORT_UPLOAD"),
    (BUILD_CHECKSUM, "BUILD_CHECKSUM"),
    (DOWNLOAD, "DOWNLOAD"),
    (SHORT_DOWNLOAD, "SHORT_DOWNLOAD"),
    (SET_CAL_PAGE, "SET_CAL_PAGE"),
    (GET_CAL_PAGE, "GET_CAL_PAGE"),
    (GET_PAG_PROCESSOR_INFO, "GET_PAG_PROCESSOR_INFO"),
    (GET_SEGMENT_INFO, "GET_SEGMENT_INFO"),
    (GET_PAGE_INFO, "GET_PAGE_INFO"),
    (COPY_CAL_PAGE, "COPY_CAL_PAGE"),
    (SET_DAQ_PTR, "SET_DAQ_PTR"),
    (WRITE_DAQ, "WRITE_DAQ"),
    (SET_DAQ_LIST_MODE, "SET_DAQ_LIST_MODE"),
    (START_STOP_DAQ_LIST, "START_STOP_DAQ_LIST"),
    (START_STOP_SYNCH, "START_STOP_SYNCH"),
    (GET_DAQ_CLOCK, "GET_DAQ_CLOCK"),
    (GET_DAQ_PROCESSOR_INFO, "GET_DAQ_PROCESSOR_INFO"),
    (GET_DAQ_RESOLUTION_INFO, "GET_DAQ_RESOLUTION_INFO"),
    (GET_DAQ_EVENT_INFO, "GET_DAQ_EVENT_INFO"),
    (FREE_DAQ, "FREE_DAQ"),
    (ALLOC_DAQ, "ALLOC_DAQ"),
    (ALLOC_ODT, "ALLOC_ODT"),
    (ALLOC_ODT_ENTRY, "ALLOC_ODT_ENTRY"),
];
