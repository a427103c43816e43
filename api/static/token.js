// spm-planner playground: the service's API token (SPM_API_TOKEN, docs/operations.md). It is
// typed into the page's token field and kept in this tab's sessionStorage only (gone when the
// tab closes; the page sends it to its own service alone). Every fetch to /v1 sends it as
// "Authorization: Bearer <token>"; the /v1/stream WebSocket, on which a browser cannot set that
// header, offers it as the subprotocol "bearer.<the token as unpadded base64url>" next to
// "spm-planner", which the service names back when it accepts (api/access.py).
"use strict";

const KEY = "spm-planner.api-token"; // the sessionStorage key
export const STREAM_PROTOCOL = "spm-planner";
const BEARER_PROTOCOL = "bearer.";

export function token() {
  // The token typed in this tab, "" without one (or where storage is refused).
  try {
    return sessionStorage.getItem(KEY) || "";
  } catch (err) {
    return "";
  }
}

export function setToken(value) {
  const typed = (value || "").trim();
  if (typed) sessionStorage.setItem(KEY, typed);
  else sessionStorage.removeItem(KEY);
}

export function authorization() {
  // The headers that carry the token on a fetch to /v1: none without one.
  const typed = token();
  return typed ? { Authorization: `Bearer ${typed}` } : {};
}

function base64url(text) {
  // UTF-8 bytes, base64 with - and _ for + and /, no padding: a subprotocol's characters only
  let binary = "";
  for (const byte of new TextEncoder().encode(text)) binary += String.fromCharCode(byte);
  return btoa(binary).replace(/\+/g, "-").replace(/\//g, "_").replace(/=+$/, "");
}

export function streamProtocols() {
  // The subprotocols of a /v1/stream WebSocket: spm-planner, and the token's when there is one.
  const typed = token();
  return typed ? [STREAM_PROTOCOL, BEARER_PROTOCOL + base64url(typed)] : [STREAM_PROTOCOL];
}
