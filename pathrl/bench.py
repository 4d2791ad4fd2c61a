"""``python -m pathrl.bench peers ...``: the peer benchmark (:mod:`pathrl.peers.benchmark`)."""

from pathrl.peers.benchmark import main

if __name__ == "__main__":
    main()
