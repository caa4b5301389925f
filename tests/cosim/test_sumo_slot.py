"""The one lock of "one libsumo simulation per process" (cosim/sumo_slot.py)."""
import threading

from cosim.sumo_slot import SimulationSlot


def test_a_second_simulation_is_refused_in_any_thread():
    slot = SimulationSlot()
    assert slot.take()
    assert not slot.take()                       # same thread, one already runs
    other: list[bool] = []
    t = threading.Thread(target=lambda: other.append(slot.take()))
    t.start()
    t.join()
    assert other == [False]                      # another thread
    slot.give_back()
    assert slot.take()
    slot.give_back()


def test_a_run_holding_the_slot_starts_its_own_simulation_and_others_wait():
    slot = SimulationSlot()
    order: list[str] = []
    with slot:                                   # a batch task: the whole run
        assert slot.take()                       # its simulation
        t = threading.Thread(target=lambda: (slot.__enter__(), order.append("second"),
                                             slot.__exit__()))
        t.start()
        t.join(0.2)
        assert t.is_alive() and not order        # the other task waits its turn
        order.append("first")
        slot.give_back()
    t.join(5)
    assert order == ["first", "second"]
