//! `qft serve`: the interactive loop-shaping page on a local web server ([`crate::serve`]).

use super::inputs::{ExportArgs, InputError};
use super::{CommandError, Exit};
use crate::serve::{REQUEST_TIME_LIMIT, Session, serve};
use std::net::{IpAddr, Ipv4Addr, SocketAddr};
use std::time::Duration;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// The design the page starts from (its specs are those of every analysis), the plant, and
    /// the folder the page's exports are written under (each in a folder of its own).
    #[command(flatten)]
    inputs: ExportArgs,
    /// TCP port; 0 picks a free one (the address is printed).
    #[arg(long, value_name = "N", default_value_t = 8470)]
    port: u16,
    /// Address to listen on: 127.0.0.1 (this machine only) unless given. On 0.0.0.0 (every
    /// address) any Host header is served and the token is the only check.
    #[arg(long, value_name = "IP", default_value_t = IpAddr::V4(Ipv4Addr::LOCALHOST))]
    host: IpAddr,
    /// What one request may take, its wait for earlier ones included; past it the request is
    /// stopped and answered 503.
    #[arg(long, value_name = "SECONDS", default_value_t = REQUEST_TIME_LIMIT)]
    request_time_limit: f64,
}

pub fn run(args: &Args) -> Result<Exit, CommandError> {
    let limit = args.request_time_limit;
    if !(limit.is_finite() && (1.0..=86_400.0).contains(&limit)) {
        let allowed = "give a number of seconds from 1 to 86400";
        return Err(InputError::Flag { flag: "request-time-limit", value: limit.to_string(), allowed }.into());
    }
    let (d, u) = args.inputs.load()?;
    eprintln!("qft serve: templates and bounds of 3^10 plants ...");
    let addr = SocketAddr::new(args.host, args.port);
    serve(Session::new(u, d, args.inputs.out.clone(), Duration::from_secs_f64(limit)), addr)
        .map_err(|e| CommandError::Serve { addr: addr.to_string(), message: e.to_string() })?;
    Ok(Exit::Success)
}
