"""Construction signatures claimed per release (``signatures``, unique by (release, signature))."""

from __future__ import annotations

from sqlalchemy import Connection, text


def claim(conn: Connection, release_id: int, signature: str, slot: int) -> int:
    """Claim ``signature`` for ``slot``; returns the slot that holds it (``slot`` when claimed or held by it)."""
    holder = conn.execute(text(
        "INSERT INTO signatures (release_id, signature, slot) VALUES (:r, :sig, :s) "
        "ON CONFLICT ON CONSTRAINT uq_signatures_release_signature DO NOTHING RETURNING slot"),
        {"r": release_id, "sig": signature, "s": slot}).scalar()
    if holder is None:
        holder = conn.execute(text("SELECT slot FROM signatures WHERE release_id = :r AND signature = :sig"),
                              {"r": release_id, "sig": signature}).scalar()
    return int(holder) if holder is not None else 0  # released meanwhile: not this slot's (slots are >= 1)
