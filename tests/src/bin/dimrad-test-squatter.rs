//! A foreign process for the fault tests: creates the stair-event service
//! of a deployment with another payload type (`u64`) than DimRad's, as a
//! process built from another version would, prints `ready`, and waits to
//! be killed.
//!
//! `dimrad-test-squatter ICEORYX2_CONFIG SERVICE_PREFIX`

use dimrad_ipc::events::StairEvent;
use dimrad_ipc::{Ipc, IpcSettings};
use iceoryx2::prelude::*;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let (Some(config), Some(prefix)) = (args.next(), args.next()) else {
        return Err("usage: dimrad-test-squatter ICEORYX2_CONFIG SERVICE_PREFIX".into());
    };
    let settings = IpcSettings {
        iceoryx2_config: config.into(),
        service_prefix: prefix,
        transport: dimrad_ipc::Transport::SharedMemory,
    };
    let ipc = Ipc::open(&settings, "squatter")?;
    let name = ServiceName::new(&ipc.service_name::<StairEvent>())?;
    let service = ipc
        .node()
        .service_builder(&name)
        .publish_subscribe::<u64>()
        .create()?;
    let _publisher = service.publisher_builder().create()?;
    println!("ready");
    loop {
        std::thread::sleep(std::time::Duration::from_secs(1));
    }
}
