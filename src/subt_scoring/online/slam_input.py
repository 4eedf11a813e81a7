"""What a LiDAR SLAM was given and what it took: the results' "slam_input" block.

    "slam_input": {"topic": "/chinook/ouster/points", "scans": 1201, "processed": 1201,
                   "dropped": 0}

`scans`: the messages the played bags hold on the SLAM's input topic (from their index);
`processed`: the scans the SLAM registered (the LiDAR adapter's latched ~processed count);
`dropped`: their difference. A benchmark's numbers are only comparable when dropped is 0:
a SLAM that missed scans (a queue overflowed, a scan without TF) was run on other input.
None where a count is unknown (a bag container without per-topic counts, no count from
the SLAM).
"""

from typing import List, Optional



def bag_scans(bags, topic) -> Optional[int]:
    """Messages on `topic` over the bags (paths), from their index; None when a bag's
    container does not say. Raises SubtScoringError for an unreadable bag."""
    from ..bags import open_bag
    total = 0
    for path in bags:
        count = open_bag(path, need_tf=False).message_count(topic)
        if count is None:
            return None
        total += count
    return total


def bag_scan_times(bags, topic) -> Optional[List[int]]:
    """The record times (ns, sorted) of the messages on `topic` over the bags (paths),
    from their index; None when a bag's container does not say."""
    from ..bags import open_bag
    times = []
    for path in bags:
        t = open_bag(path, need_tf=False).record_times(topic)
        if t is None:
            return None
        times.extend(t)
    return sorted(times)


def slam_input_block(topic, scans: Optional[int], processed: Optional[int]) -> dict:
    dropped = scans - processed if scans is not None and processed is not None else None
    return {'topic': topic, 'scans': scans, 'processed': processed, 'dropped': dropped}


def dropped_text(block, node='the SLAM') -> Optional[str]:
    """One warning line when scans were dropped (or the count is unknown), else None."""
    if block['dropped'] == 0:
        return None
    if block['dropped'] is None:
        return ('slam_input: %s processed %s of %s scans on %s: the count is unknown, so a '
                'dropped scan would go unnoticed'
                % (node, _n(block['processed']), _n(block['scans']), block['topic']))
    if block['dropped'] < 0:
        return ('slam_input: %s processed %d scans, more than the %d the bags hold on %s: '
                'another publisher on the topic?'
                % (node, block['processed'], block['scans'], block['topic']))
    return ('slam_input: %s dropped %d of the %d scans the bags played on %s (processed %d): '
            'its numbers are for other input than the bag\'s'
            % (node, block['dropped'], block['scans'], block['topic'], block['processed']))


def _n(v):
    return 'an unknown number' if v is None else str(v)

