"""Construction signatures claimed per release (``signatures``, unique by (release, signature))."""

from __future__ import annotations

from collections.abc import Sequence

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


def claim_many(conn: Connection, release_id: int,
               claims: Sequence[tuple[int, str]]) -> tuple[dict[tuple[int, str], int], set[tuple[int, str]]]:
    """:func:`claim` of many (slot, signature) pairs in one statement, in their order (an earlier pair wins a
    signature two pairs share, as sequential claims would); returns each pair's holder slot (0: none) and
    the pairs this call claimed (as opposed to found held already)."""
    if not claims:
        return {}, set()
    fresh: dict[str, int] = {str(sig): int(slot) for sig, slot in conn.execute(text(
        "INSERT INTO signatures (release_id, signature, slot) "
        "SELECT :r, t.sig, t.slot FROM unnest(CAST(:sigs AS text[]), CAST(:slots AS integer[])) "
        "  WITH ORDINALITY AS t(sig, slot, n) ORDER BY t.n "
        "ON CONFLICT ON CONSTRAINT uq_signatures_release_signature DO NOTHING RETURNING signature, slot"),
        {"r": release_id, "sigs": [s for _, s in claims], "slots": [int(s) for s, _ in claims]})}
    holders = dict(fresh)
    held = [sig for _, sig in claims if sig not in holders]
    if held:
        holders.update({str(sig): int(slot) for sig, slot in conn.execute(text(
            "SELECT signature, slot FROM signatures WHERE release_id = :r AND signature = ANY(CAST(:sigs AS text[]))"),
            {"r": release_id, "sigs": held})})
    return ({(int(slot), sig): holders.get(sig, 0) for slot, sig in claims},
            {(slot, sig) for sig, slot in fresh.items()})


def transfer(conn: Connection, release_id: int, signature: str, holder: int, slot: int) -> bool:
    """Give ``signature``, claimed by ``holder``, to ``slot``; False when ``holder`` no longer holds it."""
    return conn.execute(text(
        "UPDATE signatures SET slot = :to WHERE release_id = :r AND signature = :sig AND slot = :from RETURNING slot"),
        {"r": release_id, "sig": signature, "from": holder, "to": slot}).first() is not None
